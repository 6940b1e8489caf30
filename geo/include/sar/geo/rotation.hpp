// Attitudes and the rotation chain of the paper's Eq. 5, with Eigen. The camera frame follows the
// paper: X is the optical axis, Y points to the image's right, Z to the image's bottom.
// Every convention is stated once in docs/frames.md and checked by tests/geo/rotation_test.cpp.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>

namespace sar::geo {

/// Vehicle attitude: aerospace ZYX (yaw, then pitch, then roll) from local NED to the body frame
/// (X nose, Y right wing, Z down).
struct Attitude {
  double roll_rad = 0.0;   ///< about body X, positive right wing down
  double pitch_rad = 0.0;  ///< about body Y, positive nose up, [-pi/2, pi/2]
  double yaw_rad = 0.0;    ///< about NED Down, positive clockwise from north seen from above
};

/// Throws sar::InputError naming `what` when an angle is NaN/inf or |pitch| > 90 deg.
void validate_attitude(const Attitude& attitude, const std::string& what);

/// @return R such that v_ned = R * v_body: Rz(yaw) * Ry(pitch) * Rx(roll).
[[nodiscard]] Eigen::Matrix3d rotation_ned_from_body(const Attitude& attitude);
/// @return the ZYX angles of a rotation (inverse of rotation_ned_from_body away from |pitch| = 90).
[[nodiscard]] Attitude attitude_from_rotation(const Eigen::Matrix3d& rotation_ned_from_body);

/// Pan-tilt unit angles. Pan turns about the body Z (down) axis, then tilt about the panned Y axis.
/// pan = tilt = 0 points the camera along the vehicle's nose; tilt = -90 deg points it straight down.
struct PtuAngles {
  double pan_rad = 0.0;   ///< positive turns the camera to the right (clockwise seen from above)
  double tilt_rad = 0.0;  ///< positive raises the optical axis, negative lowers it
};

/// Throws sar::InputError naming `what` when an angle is NaN/inf.
void validate_ptu(const PtuAngles& ptu, const std::string& what);

/// @return R such that v_body = R * v_ptu: Rz(pan) * Ry(tilt).
[[nodiscard]] Eigen::Matrix3d rotation_body_from_ptu(const PtuAngles& ptu);

/// @return R such that v_camera = R * v_optical, from OpenCV's optical frame (x right, y down,
/// z forward) to the paper's camera frame (X forward, Y right, Z down).
[[nodiscard]] Eigen::Matrix3d rotation_camera_from_optical();

/// How a camera sits on the vehicle: the pan-tilt unit's rotation centre in the body frame, and
/// the camera (fixed on the PTU head) by a lever arm and a small mounting rotation.
struct CameraMounting {
  Eigen::Vector3d ptu_position_body_m = Eigen::Vector3d::Zero();  ///< PTU centre, body frame
  Eigen::Vector3d camera_offset_ptu_m = Eigen::Vector3d::Zero();  ///< camera centre, PTU head frame
  Eigen::Matrix3d rotation_ptu_from_camera = Eigen::Matrix3d::Identity();  ///< v_ptu = R * v_camera
};

/// The vehicle's reference point (navigation solution) and attitude in the local NED frame.
struct VehiclePose {
  Eigen::Vector3d position_ned_m = Eigen::Vector3d::Zero();
  Attitude attitude;
};

/// A camera's centre and orientation in the local NED frame.
struct CameraPose {
  Eigen::Vector3d position_ned_m = Eigen::Vector3d::Zero();
  Eigen::Matrix3d rotation_ned_from_camera = Eigen::Matrix3d::Identity();  ///< v_ned = R * v_camera

  /// The paper's v_cam for the principal point: the optical axis (camera X) in NED.
  [[nodiscard]] Eigen::Vector3d optical_axis_ned() const { return rotation_ned_from_camera.col(0); }
  /// @return R such that v_ned = R * v_optical (OpenCV's optical frame).
  [[nodiscard]] Eigen::Matrix3d rotation_ned_from_optical() const {
    return rotation_ned_from_camera * rotation_camera_from_optical();
  }
};

/// The chain of Eq. 5: P_heli * P_ptu * P_mount, and the camera centre through the lever arms.
[[nodiscard]] CameraPose camera_pose(const VehiclePose& vehicle, const PtuAngles& ptu,
                                     const CameraMounting& mounting);

/// A stabilised gimbal's attitude in the world (local NED) frame, as DJI and most gimbals report
/// it (`Gimbal{Roll,Pitch,Yaw}Degree`): aerospace ZYX like the vehicle's, applied to the camera
/// frame. yaw is the optical axis's heading (clockwise from north, not relative to the airframe),
/// pitch its elevation (-90 deg = straight down, image top towards the heading), roll turns the
/// image about the optical axis.
struct GimbalAttitude {
  double roll_rad = 0.0;
  double pitch_rad = 0.0;  ///< [-pi/2, pi/2]
  double yaw_rad = 0.0;
};

/// Throws sar::InputError naming `what` when an angle is NaN/inf or |pitch| > 90 deg.
void validate_gimbal(const GimbalAttitude& gimbal, const std::string& what);

/// @return R such that v_ned = R * v_camera for a gimbal pointed in the world frame:
/// Rz(yaw) * Ry(pitch) * Rx(roll) (the same as a PTU on a level vehicle heading `yaw` with pan 0,
/// tilt `pitch`, then the roll about the optical axis).
[[nodiscard]] Eigen::Matrix3d rotation_ned_from_gimbal(const GimbalAttitude& gimbal);

/// The camera pose from a world-frame gimbal: R_ned_from_gimbal * P_mount. The camera centre is
/// the gimbal's centre (the PTU position, carried by the vehicle's attitude) plus the camera's
/// offset on the gimbal head (turned by the gimbal).
[[nodiscard]] CameraPose camera_pose_from_gimbal(const VehiclePose& vehicle, const GimbalAttitude& gimbal_world,
                                                 const CameraMounting& mounting);

[[nodiscard]] constexpr double deg_to_rad(double deg) { return deg * 0.017453292519943295; }
[[nodiscard]] constexpr double rad_to_deg(double rad) { return rad * 57.29577951308232; }

}  // namespace sar::geo
