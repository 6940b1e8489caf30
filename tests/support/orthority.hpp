// The orthority test set (../shared/data/orthority): the four DJI Phantom 4 RTK frames' camera as
// OpenSfM calibrated it and their bundle-adjusted poses, for tests that check our conventions
// against a pose no one here computed.
#pragma once

#include <sar/geo/camera.hpp>
#include <sar/geo/geodesy.hpp>
#include <sar/geo/rotation.hpp>

#include "test_data.hpp"

#include <nlohmann/json.hpp>

#include <optional>

namespace sar::test {

inline const std::filesystem::path kOrthority = "orthority";

struct OpenSfm {
  nlohmann::json reconstruction;
  std::optional<geo::Camera> camera;
  std::optional<geo::LocalFrame> frame;  // OpenSfM's topocentric origin, as NED
};

inline OpenSfm load_opensfm() {
  OpenSfm f;
  f.reconstruction = nlohmann::json::parse(
      read_text(shared_data_dir() / kOrthority / "odm/opensfm/reconstruction.json"))[0];
  const auto& cam = f.reconstruction["cameras"].begin().value();
  // OpenSfM normalises by the larger side and puts pixel centres at +0.5.
  const int w = cam["width"], h = cam["height"];
  const double s = std::max(w, h);
  geo::CameraIntrinsics k;
  k.width_px = w;
  k.height_px = h;
  k.fx_px = cam["focal_x"].get<double>() * s;
  k.fy_px = cam["focal_y"].get<double>() * s;
  k.cx_px = 0.5 * w - 0.5 + cam["c_x"].get<double>() * s;
  k.cy_px = 0.5 * h - 0.5 + cam["c_y"].get<double>() * s;
  k.distortion = {cam["k1"], cam["k2"], cam["p1"], cam["p2"], cam["k3"]};
  f.camera.emplace(k);
  const auto& ref = f.reconstruction["reference_lla"];
  f.frame.emplace(geo::Geodetic{ref["latitude"], ref["longitude"], ref["altitude"]});
  return f;
}

/// OpenSfM: x_optical = R x_world + t with world = east-north-up; camera centre = -R^T t.
inline geo::CameraPose bundle_adjusted_pose(const nlohmann::json& shot) {
  const auto& r = shot["rotation"];
  const Eigen::Vector3d a(r[0].get<double>(), r[1].get<double>(), r[2].get<double>());
  const Eigen::Matrix3d r_optical_from_enu = Eigen::AngleAxisd(a.norm(), a.normalized()).toRotationMatrix();
  const auto& tj = shot["translation"];
  const Eigen::Vector3d t(tj[0].get<double>(), tj[1].get<double>(), tj[2].get<double>());
  Eigen::Matrix3d ned_from_enu;
  ned_from_enu << 0, 1, 0, 1, 0, 0, 0, 0, -1;
  geo::CameraPose pose;
  pose.position_ned_m = ned_from_enu * (-r_optical_from_enu.transpose() * t);
  pose.rotation_ned_from_camera =
      ned_from_enu * r_optical_from_enu.transpose() * geo::rotation_camera_from_optical().transpose();
  return pose;
}

}  // namespace sar::test
