// Elevation models through GDAL: what we write reads back; datums; bad files name themselves;
// the orthority DSM (real, UTM 51N) becomes a local grid with its no-data holes.
#include <sar/geo/dem.hpp>
#include <sar/geo/error.hpp>
#include <sar/geo/projection.hpp>

#include "test_data.hpp"

#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>

namespace sar::geo {
namespace {

namespace fs = std::filesystem;

// Two hills on a 5 m grid, 400 x 300 m.
TerrainGrid hills() {
  const int rows = 61, cols = 81;
  std::vector<double> up(static_cast<std::size_t>(rows) * cols);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      const double n = -150 + 5.0 * r, e = -200 + 5.0 * c;
      up[static_cast<std::size_t>(r) * cols + c] =
          8.0 * std::exp(-((n - 40) * (n - 40) + (e + 60) * (e + 60)) / 3000.0) +
          5.0 * std::exp(-((n + 50) * (n + 50) + (e - 90) * (e - 90)) / 2000.0) - 1.0;
    }
  return TerrainGrid({-150, -200}, 5.0, rows, cols, up);
}

TEST(Dem, WhatWeWriteReadsBackAtThePosts) {
  const fs::path dir = sar::test::scratch_dir("dem-roundtrip");
  const LocalFrame frame({55.703, 13.405, 60.0});
  const TerrainGrid t = hills();
  save_dem_geotiff(dir / "hills.tif", t, frame);
  const TerrainGrid back = load_dem(dir / "hills.tif", frame, {});
  EXPECT_NEAR(back.spacing_m(), 5.0, 1e-6);
  double worst = 0;
  for (double n = -140; n <= 140; n += 7.3)
    for (double e = -190; e <= 190; e += 6.1) worst = std::max(worst, std::abs(back.height_up_m(n, e) - t.height_up_m(n, e)));
  EXPECT_LT(worst, 0.01);  // float32 heights, bilinear on the same posts
  // The same heights as orthometric with a geoid 35 m above the ellipsoid: 35 m higher.
  const TerrainGrid geoid = load_dem(dir / "hills.tif", frame, {VerticalDatum::Kind::orthometric, 35.0});
  EXPECT_NEAR(geoid.height_up_m(40, -60) - back.height_up_m(40, -60), 35.0, 1e-6);
  // Coarser posts on request.
  EXPECT_NEAR(load_dem(dir / "hills.tif", frame, {}, 10.0).spacing_m(), 10.0, 1e-12);
  fs::remove_all(dir);
}

// Heights stored with a band scale and offset (integer DEMs) are the converted heights: with
// scale 0.5 and offset 100 a stored height h stands at 100 + h / 2. Several bands are refused; an alpha band
// beside the heights is read.
TEST(Dem, BandScaleAndOffsetAreApplied) {
  const fs::path dir = sar::test::scratch_dir("dem-scale");
  const LocalFrame frame({55.703, 13.405, 60.0});
  const TerrainGrid t = hills();
  save_dem_geotiff(dir / "hills.tif", t, frame);
  const std::string in = (dir / "hills.tif").string(), scaled = (dir / "scaled.tif").string();
  ASSERT_EQ(std::system(("gdal_translate -q -a_scale 0.5 -a_offset 100 " + in + " " + scaled).c_str()), 0);
  const TerrainGrid back = load_dem(scaled, frame, {});
  for (const auto& [n, e] : {std::pair{40.0, -60.0}, {-50.0, 90.0}, {0.0, 0.0}})
    // Stored above the ellipsoid (the origin's 60 m plus the hill), read back above the origin.
    EXPECT_NEAR(back.height_up_m(n, e), 100 + 0.5 * (60 + t.height_up_m(n, e)) - 60, 0.01) << n << ", " << e;
  const std::string three = (dir / "three.tif").string();
  ASSERT_EQ(std::system(("gdal_translate -q -b 1 -b 1 -b 1 " + in + " " + three).c_str()), 0);
  try {
    (void)load_dem(three, frame, {});
    ADD_FAILURE() << "a three-band raster was read as heights";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(
                  "needs one band of heights (and at most an alpha band) of at least 2 x 2 pixels (has 3"),
              std::string::npos)
        << e.what();
  }
  // Heights with an alpha band (gdalwarp -dstalpha): read, transparent pixels no ground.
  const std::string alpha = (dir / "alpha.tif").string();
  ASSERT_EQ(std::system(("gdalwarp -q -dstalpha " + in + " " + alpha).c_str()), 0);
  EXPECT_NEAR(load_dem(alpha, frame, {}).height_up_m(40, -60), t.height_up_m(40, -60), 0.01);
  fs::remove_all(dir);
}

TEST(Dem, BadFilesNameThemselves) {
  const fs::path dir = sar::test::scratch_dir("dem-bad");
  const LocalFrame frame({55.703, 13.405, 60.0});
  auto message = [&](const fs::path& f, std::optional<double> spacing = std::nullopt, long max_posts = 25'000'000) {
    try {
      (void)load_dem(f, frame, {}, spacing, max_posts);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("(loaded)");
  };
  EXPECT_NE(message(dir / "absent.tif").find("absent.tif: no such file"), std::string::npos);
  std::ofstream(dir / "text.tif") << "not a raster";
  EXPECT_NE(message(dir / "text.tif").find("text.tif: not a raster"), std::string::npos);
  std::ofstream(dir / "grid.asc") << "ncols 3\nnrows 3\nxllcorner 0\nyllcorner 0\ncellsize 1\n1 2 3\n4 5 6\n7 8 9\n";
  EXPECT_NE(message(dir / "grid.asc").find("no coordinate reference system"), std::string::npos);
  save_dem_geotiff(dir / "hills.tif", hills(), frame);
  EXPECT_NE(message(dir / "hills.tif", 0.001).find("exceed"), std::string::npos);  // absurd post count
  EXPECT_NE(message(dir / "hills.tif", std::nullopt, 100).find("exceed"), std::string::npos);
  fs::remove_all(dir);
}

TEST(Dem, OrthorityDsmHasItsReliefAndHoles) {
  SAR_REQUIRE_SHARED_DATA("orthority");
  const fs::path dsm = sar::test::shared_data_dir() / "orthority/odm/odm_dem/dsm.tif";
  const LocalFrame frame({24.6797, 120.9514, 80.0});
  const TerrainGrid t = load_dem(dsm, frame, {});
  EXPECT_NEAR(t.spacing_m(), 0.8, 1e-6);
  // gdalinfo: heights 57.2 .. 112.9 m, 90 % valid; here relative to the frame's 80 m.
  EXPECT_NEAR(t.min_height_up_m(), 57.24 - 80, 0.5);
  EXPECT_NEAR(t.max_height_up_m(), 112.93 - 80, 0.5);
  int valid = 0, total = 0;
  for (int r = 0; r < t.rows(); r += 5)
    for (int c = 0; c < t.cols(); c += 5) {
      const Eigen::Vector2d p = t.south_west_corner_m() + t.spacing_m() * Eigen::Vector2d(r, c);
      ++total;
      valid += std::isfinite(t.height_up_m(p.x(), p.y())) ? 1 : 0;
    }
  EXPECT_GT(valid, 0.75 * total);  // the raster's own holes, and the rotation of UTM against north
  EXPECT_LT(valid, total);
}

TEST(TerrainGrid, HolesMeetNoGroundAndRaysMayEnterFromOutside) {
  std::vector<double> up(11 * 11, 0.0);
  up[5 * 11 + 5] = std::nan("");  // one post without data in the middle
  const TerrainGrid t({0, 0}, 1.0, 11, 11, up, TerrainGrid::Holes::allowed);
  EXPECT_THROW(TerrainGrid({0, 0}, 1.0, 11, 11, up), InputError);  // refused unless allowed
  // Straight down onto the hole: no ground there.
  const GroundHit hole = intersect_terrain({{5.2, 5.2, -10}, {0, 0, 1}}, t);
  EXPECT_EQ(hole.status, GroundStatus::outside_terrain) << hole.reason;
  EXPECT_NE(hole.reason.find("hole"), std::string::npos);
  // Down onto good ground.
  const GroundHit good = intersect_terrain({{2.0, 2.0, -10}, {0, 0, 1}}, t);
  ASSERT_TRUE(good) << good.reason;
  EXPECT_NEAR(good.point_ned_m.z(), 0.0, 1e-6);
  // A camera west of the grid looking east and down enters it and meets the ground.
  const Eigen::Vector3d dir = Eigen::Vector3d(0, 1, 1).normalized();
  const GroundHit entered = intersect_terrain({{2.0, -5.0, -8}, dir}, t);
  ASSERT_TRUE(entered) << entered.reason;
  EXPECT_NEAR(entered.point_ned_m.y(), 3.0, 1e-6);
  EXPECT_THROW(TerrainGrid({0, 0}, 1.0, 2, 2, std::vector<double>(4, std::nan("")), TerrainGrid::Holes::allowed),
               InputError);
}

TEST(Footprint, OnTerrainFollowsTheRelief) {
  // A nadir camera 50 m above a plateau 10 m high sees a smaller patch than over flat ground.
  std::vector<double> up(201 * 201, 10.0);
  const TerrainGrid plateau({-100, -100}, 1.0, 201, 201, up);
  const Camera cam(CameraIntrinsics::from_hfov(640, 480, deg_to_rad(50)));
  VehiclePose v;
  v.position_ned_m = {0, 0, -50};
  const CameraPose pose = camera_pose(v, {0, deg_to_rad(-90)}, {});
  const double on_terrain = boost::geometry::area(footprint_on_terrain(cam, pose, plateau));
  const double on_plane = boost::geometry::area(footprint_on_plane(cam, pose, Plane::level(0.0)));
  EXPECT_NEAR(on_terrain / on_plane, (40.0 / 50.0) * (40.0 / 50.0), 1e-3);
}

}  // namespace
}  // namespace sar::geo
