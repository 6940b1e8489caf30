// DJI stills as the drone wrote them: the XMP pose (Exiv2), the pairing, EXIF intrinsics, and the
// real check no simulator gives: the oblique H20N still's image centre lands on its laser target.
#include <sar/flight/dji.hpp>
#include <sar/flight/source.hpp>
#include <sar/geo/error.hpp>
#include <sar/geo/projection.hpp>

#include "test_data.hpp"

#include <exiv2/exiv2.hpp>
#include <gtest/gtest.h>

namespace sar::flight {
namespace {

namespace fs = std::filesystem;

const fs::path kH20n = "dji-m300-h20n/DJI_0006_R.JPG";

// A copy of a still with some XMP tags removed and others set (as other models write them).
fs::path edited_copy(const fs::path& from, const fs::path& to, const std::vector<std::string>& remove,
                     const std::vector<std::pair<std::string, std::string>>& set) {
  fs::copy_file(from, to, fs::copy_options::overwrite_existing);
  auto image = Exiv2::ImageFactory::open(to.string());
  image->readMetadata();
  Exiv2::XmpData xmp = image->xmpData();
  for (const auto& key : remove) {
    const auto it = xmp.findKey(Exiv2::XmpKey("Xmp.drone-dji." + key));
    if (it != xmp.end()) xmp.erase(it);
  }
  for (const auto& [key, value] : set) xmp["Xmp.drone-dji." + key] = value;
  image->setXmpData(xmp);
  image->writeMetadata();
  return to;
}

TEST(DjiStill, H20nXmpReadsAsWritten) {
  SAR_REQUIRE_SHARED_DATA(kH20n.parent_path());
  const DjiStill s = read_dji_still(sar::test::shared_data_dir() / kH20n);
  EXPECT_EQ(s.make, "DJI");
  EXPECT_EQ(s.width_px, 640);
  EXPECT_EQ(s.height_px, 512);
  EXPECT_DOUBLE_EQ(s.lat_deg, 22.596196357);
  EXPECT_DOUBLE_EQ(s.lon_deg, 114.007268015);
  EXPECT_DOUBLE_EQ(s.absolute_alt_m, 90.337);
  EXPECT_DOUBLE_EQ(s.relative_alt_m, 42.602);
  EXPECT_NEAR(geo::rad_to_deg(s.gimbal.pitch_rad), -32.9, 1e-9);
  EXPECT_NEAR(geo::rad_to_deg(s.gimbal.yaw_rad), -106.6, 1e-9);
  EXPECT_NEAR(geo::rad_to_deg(s.flight.yaw_rad), -86.0, 1e-9);
  EXPECT_DOUBLE_EQ(s.lrf_distance_m, 79.572);
  EXPECT_DOUBLE_EQ(s.lrf_abs_alt_m, 47.0);
  EXPECT_DOUBLE_EQ(s.focal_length_mm, 6.0);
  EXPECT_DOUBLE_EQ(s.focal_35mm_mm, 29.0);
}

// The image centre from the XMP pose, on level ground at `ground_alt_m`: how far from the
// laser rangefinder's target (metres, on the ellipsoid).
double centre_to_laser_target_m(const DjiStill& s, double ground_alt_m) {
  const geo::LocalFrame frame({s.lat_deg, s.lon_deg, ground_alt_m});
  const geo::Camera camera = camera_from_exif(s).camera;
  geo::VehiclePose v;
  v.position_ned_m = frame.to_ned({s.lat_deg, s.lon_deg, s.absolute_alt_m});
  v.attitude = s.flight;
  const geo::CameraPose pose = geo::camera_pose_from_gimbal(v, s.gimbal, {});
  const geo::GroundHit hit = geo::locate_on_plane(camera, pose, {319.5, 255.5}, geo::Plane::level(0.0));
  EXPECT_TRUE(hit) << hit.reason;
  const geo::Geodetic g = frame.to_geodetic(hit.point_ned_m);
  std::cout << "  ground at " << ground_alt_m << " m: range " << hit.range_m << " m (laser " << s.lrf_distance_m << ")\n";
  return geo::geodesic_inverse(g, {s.lrf_lat_deg, s.lrf_lon_deg, 0}).distance_m;
}

TEST(DjiStill, H20nImageCentreLandsOnTheLaserTarget) {
  SAR_REQUIRE_SHARED_DATA(kH20n.parent_path());
  const DjiStill s = read_dji_still(sar::test::shared_data_dir() / kH20n);
  // GimbalYawDegree is a heading (-106.6), not relative to the airframe (-86.0 + ...): taking it
  // as relative would turn the view by 86 degrees and miss by about 90 m.
  const double flat_m = centre_to_laser_target_m(s, s.absolute_alt_m - s.relative_alt_m);
  const double at_target_m = centre_to_laser_target_m(s, s.lrf_abs_alt_m);
  std::cout << "H20N centre to laser target: " << flat_m << " m on the take-off ground, " << at_target_m
            << " m at the target's height\n";
  EXPECT_LT(flat_m, 2.0);
  EXPECT_LT(at_target_m, 0.5);
}

TEST(DjiStill, MissingOrMisspeltTagsNameThemselves) {
  SAR_REQUIRE_SHARED_DATA(kH20n.parent_path());
  const fs::path dir = sar::test::scratch_dir("dji-tags");
  const fs::path src = sar::test::shared_data_dir() / kH20n;
  // DJI's own misspelling on some models.
  const DjiStill misspelt = read_dji_still(edited_copy(src, dir / "DJI_0001_R.JPG", {"GpsLongitude"},
                                                       {{"GpsLongtitude", "+114.007268015"}}));
  EXPECT_DOUBLE_EQ(misspelt.lon_deg, 114.007268015);
  for (const std::string tag : {"GimbalYawDegree", "AbsoluteAltitude", "GpsLatitude", "FlightPitchDegree"}) {
    const fs::path f = edited_copy(src, dir / "DJI_0002_R.JPG", {tag}, {});
    try {
      (void)read_dji_still(f);
      ADD_FAILURE() << tag << " removed, still read";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(tag), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("DJI_0002_R.JPG"), std::string::npos) << e.what();
    }
  }
  const fs::path bad = edited_copy(src, dir / "DJI_0003_R.JPG", {}, {{"GimbalPitchDegree", "down"}});
  EXPECT_THROW((void)read_dji_still(bad), InputError);
  const fs::path steep = edited_copy(src, dir / "DJI_0004_R.JPG", {}, {{"GimbalPitchDegree", "-120"}});
  EXPECT_THROW((void)read_dji_still(steep), InputError);
  // Heights in the range every other reader holds them to; a 300-digit number is not shown whole.
  for (const auto& [tag, value] : std::vector<std::pair<std::string, std::string>>{
           {"AbsoluteAltitude", "1e9"}, {"AbsoluteAltitude", "25000"}, {"RelativeAltitude", "-5000"}}) {
    const fs::path f = edited_copy(src, dir / "DJI_0005_R.JPG", {}, {{tag, value}});
    try {
      (void)read_dji_still(f);
      ADD_FAILURE() << tag << " = " << value << " read";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("XMP drone-dji:" + tag), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("is outside [-1000, 20000]"), std::string::npos) << e.what();
    }
  }
  try {
    (void)read_dji_still(
        edited_copy(src, dir / "DJI_0006_R.JPG", {}, {{"GpsLatitude", "1" + std::string(300, '0')}}));
    ADD_FAILURE() << "latitude 1e300 read";
  } catch (const InputError& e) {
    EXPECT_LT(std::string(e.what()).size(), 300u) << e.what();
  }
  fs::remove_all(dir);
}

// A still whose image is cut short (its XMP whole) is a dropped frame naming the reason, not a
// frame libjpeg filled grey; the folder is read from its whole stills.
TEST(DjiFolder, AStillCutShortIsADroppedFrame) {
  SAR_REQUIRE_SHARED_DATA("dji-h20t");
  const fs::path dir = sar::test::scratch_dir("dji-cut");
  const fs::path survey = sar::test::shared_data_dir() / "dji-h20t";
  for (const char* still :
       {"DJI_20220602143532_0191_T.JPG", "DJI_20220602143534_0192_T.JPG", "DJI_20220602143536_0193_T.JPG"})
    fs::copy_file(survey / still, dir / still);
  const fs::path cut = dir / "DJI_20220602143532_0191_T.JPG";
  fs::resize_file(cut, fs::file_size(cut) * 6 / 10);
  FrameSource source(read_dji_folder(dir));
  std::vector<std::string> dropped;
  while (const auto f = source.next()) dropped.push_back(f->dropped);
  ASSERT_EQ(dropped.size(), 3u);
  EXPECT_NE(dropped[0].find("a JPEG cut short"), std::string::npos) << dropped[0];
  EXPECT_EQ(dropped[1], "");
  EXPECT_EQ(dropped[2], "");
  fs::remove_all(dir);
}

// The flat ground is the stills' median AbsoluteAltitude - RelativeAltitude: one off the earth is
// named with both tags (it was blamed on the mission's origin), unless the ground is given.
TEST(DjiFolder, ATakeOffGroundOffTheEarthNamesTheStillsTags) {
  SAR_REQUIRE_SHARED_DATA("dji-h20t");
  const fs::path dir = sar::test::scratch_dir("dji-ground");
  const fs::path survey = sar::test::shared_data_dir() / "dji-h20t";
  (void)edited_copy(survey / "DJI_20220602143532_0191_T.JPG", dir / "DJI_20220602143532_0191_T.JPG", {},
                    {{"RelativeAltitude", "+19000"}});
  fs::copy_file(survey / "DJI_20220602143534_0192_T.JPG", dir / "DJI_20220602143534_0192_T.JPG");
  try {
    (void)read_dji_folder(dir);
    ADD_FAILURE() << "a take-off ground at -18747.5 m read";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(
        m.find("DJI_20220602143532_0191_T.JPG: the take-off ground, AbsoluteAltitude 252.475 - "
               "RelativeAltitude 19000 = -18747.5 m (the median of the stills), is outside [-500, 9000] m"),
        std::string::npos)
        << m;
    EXPECT_NE(m.find("--ground-alt"), std::string::npos) << m;
  }
  ReadOptions given;
  given.ground_alt_m = 157.5;
  EXPECT_NEAR(*read_dji_folder(dir, given).ground_alt_m, 157.5, 1e-9);
  fs::remove_all(dir);
}

// RelativeAltitude 700 in the first still (95 m in the rest) put the ground 605 m down under the
// whole flight (70 times the area "covered", 158 candidates for 35), without a word. The median of
// the stills holds, and the report names the still that disagrees.
TEST(DjiFolder, OneStillsWrongAltitudeTagDoesNotMoveTheGround) {
  SAR_REQUIRE_SHARED_DATA("dji-h20t");
  const fs::path dir = sar::test::scratch_dir("dji-ground-median");
  const fs::path survey = sar::test::shared_data_dir() / "dji-h20t";
  (void)edited_copy(survey / "DJI_20220602143532_0191_T.JPG", dir / "DJI_20220602143532_0191_T.JPG", {},
                    {{"RelativeAltitude", "+700.0"}});
  for (const char* name : {"DJI_20220602143534_0192_T.JPG", "DJI_20220602143536_0193_T.JPG"})
    fs::copy_file(survey / name, dir / name);
  const Flight f = read_dji_folder(dir);
  ASSERT_TRUE(f.ground_alt_m.has_value());
  EXPECT_NEAR(*f.ground_alt_m, 252.475 - 94.992, 0.5);
  std::string notes;
  for (const auto& n : f.notes) notes += n + "\n";
  EXPECT_NE(notes.find("1 of 3 stills state a take-off ground more than 10 m from it (first "
                       "DJI_20220602143532_0191_T.JPG: -447.53 m)"),
            std::string::npos)
      << notes;
  fs::remove_all(dir);
}

TEST(DjiFolder, H20tSurveyIsAThermalOnlyFlightInCaptureOrder) {
  SAR_REQUIRE_SHARED_DATA("dji-h20t");
  const Flight f = read_dji_folder(sar::test::shared_data_dir() / "dji-h20t");
  EXPECT_EQ(f.kind, "dji-stills");
  EXPECT_EQ(f.pointing, Pointing::gimbal_world);
  EXPECT_EQ(f.thermal.encoding, ThermalEncoding::palette);
  EXPECT_FALSE(f.colour_camera.has_value());
  ASSERT_EQ(f.frames.size(), 20u);
  EXPECT_EQ(f.frames.front().t_s, 0.0);
  for (std::size_t i = 1; i < f.frames.size(); ++i) {
    EXPECT_TRUE(f.frames[i].problem.empty()) << f.frames[i].problem;
    const double dt = f.frames[i].t_s - f.frames[i - 1].t_s;
    EXPECT_GE(dt, 1.0) << i;  // about 1.5 s apart, whole seconds in the metadata
    EXPECT_LE(dt, 2.0) << i;
  }
  EXPECT_NEAR(geo::rad_to_deg(f.frames.front().gimbal.pitch_rad), -90.0, 1e-9);
  ASSERT_TRUE(f.ground_alt_m.has_value());
  EXPECT_NEAR(*f.ground_alt_m, 252.475 - 94.992, 1e-9);
  // No calibration given: the 35 mm equivalent (58 mm) over the diagonal, and the report says so.
  ASSERT_TRUE(f.thermal_camera.camera.has_value());
  EXPECT_NEAR(f.thermal_camera.camera->intrinsics().fx_px, 58.0 / std::hypot(36.0, 24.0) * std::hypot(640.0, 512.0), 1e-9);
  EXPECT_NE(f.thermal_camera.intrinsics_from.find("EXIF"), std::string::npos);
  bool noted = false;
  for (const auto& n : f.notes) noted |= n.find("EXIF") != std::string::npos;
  EXPECT_TRUE(noted);
}

TEST(DjiFolder, PairsThermalWithWideAndKeepsABadStillAsADroppedFrame) {
  SAR_REQUIRE_SHARED_DATA(kH20n.parent_path());
  const fs::path dir = sar::test::scratch_dir("dji-pairs");
  const fs::path src = sar::test::shared_data_dir() / kH20n;
  fs::copy_file(src, dir / "DJI_20240101120000_0001_T.JPG");
  fs::copy_file(src, dir / "DJI_20240101120000_0001_W.JPG");  // the wide camera's still of the same capture
  fs::copy_file(src, dir / "DJI_20240101120000_0001_Z.JPG");
  edited_copy(src, dir / "DJI_20240101120002_0002_T.JPG", {"GimbalYawDegree"}, {});
  fs::copy_file(src, dir / "notes.txt");
  const Flight f = read_dji_folder(dir);
  ASSERT_EQ(f.frames.size(), 2u);
  ASSERT_TRUE(f.colour_camera.has_value());
  EXPECT_EQ(f.frames[0].colour_file.filename(), "DJI_20240101120000_0001_W.JPG");
  EXPECT_TRUE(f.frames[0].problem.empty());
  EXPECT_NE(f.frames[1].problem.find("GimbalYawDegree"), std::string::npos) << f.frames[1].problem;
  EXPECT_TRUE(f.frames[1].colour_file.empty());
  EXPECT_THROW((void)read_dji_folder(sar::test::scratch_dir("dji-empty")), InputError);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace sar::flight
