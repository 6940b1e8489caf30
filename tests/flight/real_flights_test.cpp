// The orthority Phantom 4 RTK frames through the DJI reader: XMP read with Exiv2 from the TIFFs,
// the gimbal taken in the world frame; against OpenSfM's bundle-adjusted poses, on flat ground and
// on the survey's own DSM.
#include <sar/flight/dji.hpp>
#include <sar/geo/dem.hpp>
#include <sar/geo/projection.hpp>

#include "orthority.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <iostream>
#include <map>

namespace sar::flight {
namespace {

namespace fs = std::filesystem;
const std::vector<std::string> kFrames = {"100_0005_0018", "100_0005_0136", "100_0005_0140", "100_0005_0142"};

geo::CameraPose xmp_pose(const DjiStill& s, const geo::LocalFrame& frame) {
  geo::VehiclePose v;
  v.position_ned_m = frame.to_ned({s.lat_deg, s.lon_deg, s.absolute_alt_m});
  v.attitude = s.flight;
  return geo::camera_pose_from_gimbal(v, s.gimbal, {});
}

DjiStill still(const std::string& name) {
  return read_dji_still(sar::test::shared_data_dir() / sar::test::kOrthority / "odm/images" / (name + ".tif"));
}

TEST(OrthorityThroughTheReader, XmpPoseAgreesWithTheBundleAdjustment) {
  SAR_REQUIRE_SHARED_DATA(sar::test::kOrthority);
  const sar::test::OpenSfm o = sar::test::load_opensfm();
  for (const auto& name : kFrames) {
    const DjiStill s = still(name);
    EXPECT_NEAR(geo::rad_to_deg(s.gimbal.pitch_rad), -60.0, 1e-9) << name;  // GpsLongtitude read, pitch world
    const geo::CameraPose a = xmp_pose(s, *o.frame);
    const geo::CameraPose b = sar::test::bundle_adjusted_pose(o.reconstruction["shots"][name]);
    const double w = o.camera->width_px() - 1.0, h = o.camera->height_px() - 1.0;
    for (const Eigen::Vector2d& px : {Eigen::Vector2d(w / 2, h / 2), Eigen::Vector2d(0, 0), Eigen::Vector2d(w, h)}) {
      const double cosine = geo::pixel_ray(*o.camera, a, px).direction_ned.dot(geo::pixel_ray(*o.camera, b, px).direction_ned);
      EXPECT_LT(geo::rad_to_deg(std::acos(std::clamp(cosine, -1.0, 1.0))), 1.5) << name;
    }
    // The XMP position (RTK) and the bundle's camera centre (OpenSfM weighs the GPS loosely) agree
    // to about 2 m horizontally.
    EXPECT_LT((a.position_ned_m - b.position_ned_m).head<2>().norm(), 3.0) << name;
  }
}

// Ground points that several frames see (the bundle-adjusted poses on the DSM say where each lies
// in each image), located back from each frame's XMP pose: on the DSM the frames agree where the
// point is; on the flat take-off ground they scatter with the relief (57-113 m). No point is in all
// four views (the frames look outwards from a square), so these are the points three frames see,
// and those two see.
TEST(OrthorityThroughTheReader, FramesLocateCommonGroundPointsOnTheDsm) {
  SAR_REQUIRE_SHARED_DATA(sar::test::kOrthority);
  const sar::test::OpenSfm o = sar::test::load_opensfm();
  const geo::TerrainGrid dsm =
      geo::load_dem(sar::test::shared_data_dir() / sar::test::kOrthority / "odm/odm_dem/dsm.tif", *o.frame, {});
  std::vector<geo::CameraPose> bundle, telemetry;
  double ground_alt_m = 0;
  for (const auto& name : kFrames) {
    bundle.push_back(sar::test::bundle_adjusted_pose(o.reconstruction["shots"][name]));
    const DjiStill s = still(name);
    telemetry.push_back(xmp_pose(s, *o.frame));
    ground_alt_m = s.absolute_alt_m - s.relative_alt_m;
  }
  const geo::Camera& cam = *o.camera;
  const geo::Plane flat = geo::Plane::level(-(ground_alt_m - o.frame->origin().alt_m));
  // Per point: the farthest of the frames' answers from the point itself, on the DSM and on flat ground.
  std::map<int, std::vector<double>> on_dsm_m, on_flat_m;  // by how many frames see the point
  for (double n = -300; n <= 100; n += 5)
    for (double e = -100; e <= 300; e += 5) {
      const Eigen::Vector3d p(n, e, -dsm.height_up_m(n, e));
      if (!p.allFinite()) continue;
      std::vector<std::size_t> seen_by;
      for (std::size_t k = 0; k < bundle.size(); ++k) {
        const auto px = geo::project_to_pixel(cam, bundle[k], p);
        // The bundle's own ray must meet the DSM at the point (not at a tree in front of it).
        if (!px || !cam.in_image(*px)) continue;
        const geo::GroundHit own = geo::locate_on_terrain(cam, bundle[k], *px, dsm);
        if (own && (own.point_ned_m - p).norm() < 0.5) seen_by.push_back(k);
      }
      if (seen_by.size() < 2) continue;
      double worst_dsm = 0, worst_flat = 0;
      bool ok = true;
      for (const std::size_t k : seen_by) {
        const Eigen::Vector2d px = *geo::project_to_pixel(cam, bundle[k], p);
        const geo::GroundHit a = geo::locate_on_terrain(cam, telemetry[k], px, dsm);
        const geo::GroundHit b = geo::locate_on_plane(cam, telemetry[k], px, flat);
        if (!a || !b) {
          ok = false;
          break;
        }
        worst_dsm = std::max(worst_dsm, (a.point_ned_m - p).head<2>().norm());
        worst_flat = std::max(worst_flat, (b.point_ned_m - p).head<2>().norm());
      }
      if (!ok) continue;
      on_dsm_m[static_cast<int>(seen_by.size())].push_back(worst_dsm);
      on_flat_m[static_cast<int>(seen_by.size())].push_back(worst_flat);
    }
  auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  };
  for (const int frames : {2, 3}) {
    ASSERT_GT(on_dsm_m[frames].size(), 20u) << frames << " frames";
    const double dsm_m = median(on_dsm_m[frames]), flat_m = median(on_flat_m[frames]);
    std::cout << on_dsm_m[frames].size() << " ground points seen by " << frames
              << " frames: the frames' XMP poses place them within " << dsm_m << " m on the DSM, " << flat_m
              << " m on flat ground (medians of the farthest)\n";
    // The poses agree with the bundle to about a degree, 2-5 m at these 100-300 m ranges.
    EXPECT_LT(dsm_m, 5.0) << frames << " frames";
    EXPECT_GT(flat_m, 2 * dsm_m) << frames << " frames";
  }
}

}  // namespace
}  // namespace sar::flight
