// The rotation chain of the paper's Eq. 5 with Eigen's angle-axis products.
#include <sar/geo/error.hpp>
#include <sar/geo/numbers.hpp>
#include <sar/geo/rotation.hpp>

#include <cmath>
#include <numbers>

namespace sar::geo {
namespace {

// Finite, and within one turn either way: 1e300 degrees is finite, but its sine means nothing.
void require_finite(double value, const std::string& what, const char* field) {
  if (!std::isfinite(value)) throw InputError(what + "." + field + ": not a finite number");
  if (std::abs(value) > 2 * std::numbers::pi + 1e-9)
    throw InputError(what + "." + field + ": " + format_number(rad_to_deg(value)) +
                     " deg is outside [-360, 360]");
}

}  // namespace

void validate_attitude(const Attitude& a, const std::string& what) {
  require_finite(a.roll_rad, what, "roll");
  require_finite(a.pitch_rad, what, "pitch");
  require_finite(a.yaw_rad, what, "yaw");
  if (std::abs(a.pitch_rad) > std::numbers::pi / 2 + 1e-12)
    throw InputError(what + ".pitch: |pitch| " + format_number(rad_to_deg(std::abs(a.pitch_rad))) +
                     " deg exceeds 90 deg");
}

void validate_ptu(const PtuAngles& p, const std::string& what) {
  require_finite(p.pan_rad, what, "pan");
  require_finite(p.tilt_rad, what, "tilt");
}

Eigen::Matrix3d rotation_ned_from_body(const Attitude& a) {
  using Eigen::AngleAxisd;
  return (AngleAxisd(a.yaw_rad, Eigen::Vector3d::UnitZ()) * AngleAxisd(a.pitch_rad, Eigen::Vector3d::UnitY()) *
          AngleAxisd(a.roll_rad, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

Attitude attitude_from_rotation(const Eigen::Matrix3d& r) {
  // R = Rz(y) Ry(p) Rx(r): R(2,0) = -sin p, R(2,1) = cos p sin r, R(1,0) = sin y cos p.
  Attitude a;
  a.pitch_rad = std::asin(std::clamp(-r(2, 0), -1.0, 1.0));
  a.roll_rad = std::atan2(r(2, 1), r(2, 2));
  a.yaw_rad = std::atan2(r(1, 0), r(0, 0));
  return a;
}

Eigen::Matrix3d rotation_body_from_ptu(const PtuAngles& p) {
  using Eigen::AngleAxisd;
  return (AngleAxisd(p.pan_rad, Eigen::Vector3d::UnitZ()) * AngleAxisd(p.tilt_rad, Eigen::Vector3d::UnitY()))
      .toRotationMatrix();
}

Eigen::Matrix3d rotation_camera_from_optical() {
  // Columns: optical x (right) -> camera Y, optical y (down) -> camera Z, optical z -> camera X.
  Eigen::Matrix3d r;
  r << 0, 0, 1,  //
      1, 0, 0,   //
      0, 1, 0;
  return r;
}

CameraPose camera_pose(const VehiclePose& vehicle, const PtuAngles& ptu, const CameraMounting& mounting) {
  const Eigen::Matrix3d ned_from_body = rotation_ned_from_body(vehicle.attitude);
  const Eigen::Matrix3d body_from_ptu = rotation_body_from_ptu(ptu);
  CameraPose pose;
  pose.rotation_ned_from_camera = ned_from_body * body_from_ptu * mounting.rotation_ptu_from_camera;
  pose.position_ned_m = vehicle.position_ned_m +
                        ned_from_body * (mounting.ptu_position_body_m + body_from_ptu * mounting.camera_offset_ptu_m);
  return pose;
}

void validate_gimbal(const GimbalAttitude& g, const std::string& what) {
  validate_attitude({g.roll_rad, g.pitch_rad, g.yaw_rad}, what);
}

Eigen::Matrix3d rotation_ned_from_gimbal(const GimbalAttitude& g) {
  return rotation_ned_from_body({g.roll_rad, g.pitch_rad, g.yaw_rad});
}

CameraPose camera_pose_from_gimbal(const VehiclePose& vehicle, const GimbalAttitude& gimbal_world,
                                   const CameraMounting& mounting) {
  const Eigen::Matrix3d ned_from_gimbal = rotation_ned_from_gimbal(gimbal_world);
  CameraPose pose;
  pose.rotation_ned_from_camera = ned_from_gimbal * mounting.rotation_ptu_from_camera;
  pose.position_ned_m = vehicle.position_ned_m + rotation_ned_from_body(vehicle.attitude) * mounting.ptu_position_body_m +
                        ned_from_gimbal * mounting.camera_offset_ptu_m;
  return pose;
}

}  // namespace sar::geo
