// Our frame conventions against data no one here made: the four DJI Phantom 4 RTK frames of the
// orthority test set, geolocated from the drone's own telemetry and from OpenSfM's bundle-adjusted
// poses. A wrong convention (axis order, sign, pixel origin) moves the answers by tens of metres.
#include <sar/geo/geodesy.hpp>
#include <sar/geo/projection.hpp>

#include "orthority.hpp"
#include "test_data.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <iomanip>
#include <iostream>
#include <map>
#include <regex>

namespace sar::geo {
namespace {

const std::filesystem::path kSet = sar::test::kOrthority;

struct Telemetry {
  Geodetic position;
  double roll_deg = 0, pitch_deg = 0, yaw_deg = 0;  // orthority's convention: pitch from nadir
};

std::map<std::string, Telemetry> read_lla_rpy(const std::filesystem::path& file) {
  std::istringstream in(sar::test::read_text(file));
  std::string line;
  std::getline(in, line);  // header
  std::map<std::string, Telemetry> rows;
  while (std::getline(in, line)) {
    std::istringstream row(line);
    std::string name;
    Telemetry t;
    if (row >> name >> t.position.lat_deg >> t.position.lon_deg >> t.position.alt_m >> t.roll_deg >> t.pitch_deg >>
        t.yaw_deg)
      rows[name.substr(0, name.find('.'))] = t;
  }
  return rows;
}

double xmp_number(const std::string& tiff_bytes, const std::string& tag) {
  const std::regex re("drone-dji:" + tag + "=\"([-+0-9.]+)\"");
  std::smatch m;
  if (!std::regex_search(tiff_bytes, m, re)) ADD_FAILURE() << "XMP tag " << tag << " not found";
  return std::stod(m[1]);
}

struct OrthorityFrames {
  sar::test::OpenSfm opensfm;
  std::map<std::string, Telemetry> telemetry;
};

OrthorityFrames load() {
  return {sar::test::load_opensfm(), read_lla_rpy(sar::test::shared_data_dir() / kSet / "io/odm_lla_rpy.csv")};
}

CameraPose telemetry_pose(const Telemetry& t, const LocalFrame& frame) {
  // DJI's gimbal is stabilised and reports its attitude in the world frame (heading = yaw);
  // orthority's pitch is measured from nadir, so the gimbal's (from the horizon, negative down)
  // is pitch - 90; its roll turns about the optical axis.
  VehiclePose v;
  v.position_ned_m = frame.to_ned(t.position);
  const GimbalAttitude gimbal{deg_to_rad(t.roll_deg), deg_to_rad(t.pitch_deg - 90.0), deg_to_rad(t.yaw_deg)};
  return camera_pose_from_gimbal(v, gimbal, {});
}

class OrthorityFrame : public ::testing::TestWithParam<std::string> {};

TEST_P(OrthorityFrame, TelemetryAndBundleAdjustedPoseAgree) {
  SAR_REQUIRE_SHARED_DATA(kSet);
  const OrthorityFrames f = load();
  const std::string name = GetParam();
  ASSERT_TRUE(f.telemetry.count(name)) << name << " not in odm_lla_rpy.csv";
  const Telemetry& t = f.telemetry.at(name);
  const std::string tiff = sar::test::read_text(sar::test::shared_data_dir() / kSet / "odm/images" / (name + ".tif"));
  // The CSV's angles are DJI's gimbal angles in orthority's convention.
  EXPECT_NEAR(xmp_number(tiff, "GimbalPitchDegree"), t.pitch_deg - 90.0, 0.01);
  EXPECT_NEAR(xmp_number(tiff, "GimbalYawDegree"), t.yaw_deg, 0.01);
  // Ground: the take-off point's height (absolute minus relative altitude), as a level plane.
  const double ground_alt_m = xmp_number(tiff, "AbsoluteAltitude") - xmp_number(tiff, "RelativeAltitude");
  const geo::Camera& camera = *f.opensfm.camera;
  const geo::LocalFrame& frame = *f.opensfm.frame;
  const Plane ground = Plane::level(-(ground_alt_m - frame.origin().alt_m));

  const CameraPose from_telemetry = telemetry_pose(t, frame);
  const CameraPose from_bundle = sar::test::bundle_adjusted_pose(f.opensfm.reconstruction["shots"][name]);
  const double w = camera.width_px() - 1.0, h = camera.height_px() - 1.0;
  const std::pair<const char*, Eigen::Vector2d> pixels[] = {
      {"centre", {w / 2, h / 2}}, {"top-left", {0, 0}}, {"top-right", {w, 0}}, {"bottom-right", {w, h}},
      {"bottom-left", {0, h}}};
  std::ostringstream table;
  table << std::fixed << std::setprecision(2) << name << " (ground " << ground_alt_m << " m):";
  for (const auto& [label, px] : pixels) {
    const GroundHit a = locate_on_plane(camera, from_telemetry, px, ground);
    const GroundHit b = locate_on_plane(camera, from_bundle, px, ground);
    ASSERT_TRUE(a) << label << ": " << a.reason;
    ASSERT_TRUE(b) << label << ": " << b.reason;
    const double d_m = (a.point_ned_m - b.point_ned_m).head<2>().norm();
    const double angle_deg = rad_to_deg(std::acos(std::clamp(
        pixel_ray(camera, from_telemetry, px).direction_ned.dot(pixel_ray(camera, from_bundle, px).direction_ned),
        -1.0, 1.0)));
    table << " " << label << " " << d_m << " m (" << angle_deg << " deg, range " << b.range_m << " m);";
    // A wrong convention (sign, axis order, pixel origin) turns rays by tens of degrees; the
    // telemetry's gimbal angles agree with the bundle adjustment to about a degree.
    EXPECT_LT(angle_deg, 1.5) << name << " " << label;
    // On the ground that degree is ~2 m at the near edge but ~15 m at the far corners (280-310 m
    // away at 20 deg depression), so the 5 m bound holds where the range is at most 150 m.
    if (b.range_m <= 150.0) {
      EXPECT_LT(d_m, 5.0) << name << " " << label << ": telemetry " << a.point_ned_m.transpose() << " vs bundle "
                          << b.point_ned_m.transpose();
    }
  }
  std::cout << table.str() << "\n";
  RecordProperty("distances", table.str());
}

TEST_P(OrthorityFrame, TelemetryUtmMatchesTheProjectedCsv) {
  SAR_REQUIRE_SHARED_DATA(kSet);
  const OrthorityFrames f = load();
  const std::string name = GetParam();
  std::istringstream in(sar::test::read_text(sar::test::shared_data_dir() / kSet / "io/odm_xyz_opk.csv"));
  std::string line;
  bool found = false;
  while (std::getline(in, line)) {
    if (line.find("'" + name + "'") != 0) continue;
    std::istringstream row(line.substr(name.size() + 2));
    double x = 0, y = 0, z = 0;
    row >> x >> y >> z;
    const UtmPoint u = to_utm(f.telemetry.at(name).position);
    EXPECT_EQ(u.zone, 51);
    // orthority's own conversion differs from GeographicLib's by a few centimetres.
    EXPECT_NEAR(u.easting_m, x, 0.1);
    EXPECT_NEAR(u.northing_m, y, 0.1);
    found = true;
  }
  EXPECT_TRUE(found) << name << " not in odm_xyz_opk.csv";
}

INSTANTIATE_TEST_SUITE_P(DjiFrames, OrthorityFrame,
                         ::testing::Values("100_0005_0018", "100_0005_0136", "100_0005_0140", "100_0005_0142"));

}  // namespace
}  // namespace sar::geo
