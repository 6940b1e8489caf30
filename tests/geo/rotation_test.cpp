#include <sar/geo/error.hpp>
#include <sar/geo/rotation.hpp>

#include <Eigen/Dense>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

namespace sar::geo {
namespace {

constexpr double kEps = 1e-12;

void expect_vec(const Eigen::Vector3d& actual, const Eigen::Vector3d& expected, double tol = kEps) {
  EXPECT_LT((actual - expected).norm(), tol) << "actual " << actual.transpose() << " expected "
                                             << expected.transpose();
}

TEST(Attitude, ZeroIsIdentity) {
  EXPECT_LT((rotation_ned_from_body({}) - Eigen::Matrix3d::Identity()).norm(), kEps);
}

TEST(Attitude, YawTurnsTheNoseClockwise) {
  const Eigen::Matrix3d r = rotation_ned_from_body({0, 0, deg_to_rad(90)});
  expect_vec(r * Eigen::Vector3d::UnitX(), {0, 1, 0});   // nose east
  expect_vec(r * Eigen::Vector3d::UnitY(), {-1, 0, 0});  // right wing south
}

TEST(Attitude, PositivePitchRaisesTheNose) {
  const double p = deg_to_rad(30);
  expect_vec(rotation_ned_from_body({0, p, 0}) * Eigen::Vector3d::UnitX(), {std::cos(p), 0, -std::sin(p)});
}

TEST(Attitude, PositiveRollLowersTheRightWing) {
  const double r = deg_to_rad(30);
  expect_vec(rotation_ned_from_body({r, 0, 0}) * Eigen::Vector3d::UnitY(), {0, std::cos(r), std::sin(r)});
}

TEST(Attitude, OrderIsYawThenPitchThenRoll) {
  const Attitude a{deg_to_rad(10), deg_to_rad(20), deg_to_rad(30)};
  const Eigen::Matrix3d expected = rotation_ned_from_body({0, 0, a.yaw_rad}) *
                                   rotation_ned_from_body({0, a.pitch_rad, 0}) *
                                   rotation_ned_from_body({a.roll_rad, 0, 0});
  EXPECT_LT((rotation_ned_from_body(a) - expected).norm(), kEps);
}

TEST(Attitude, AnglesRoundTripThroughTheMatrix) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> angle(-3.1, 3.1), pitch(-1.5, 1.5);
  for (int i = 0; i < 1000; ++i) {
    const Attitude a{angle(rng), pitch(rng), angle(rng)};
    const Attitude b = attitude_from_rotation(rotation_ned_from_body(a));
    EXPECT_NEAR(a.roll_rad, b.roll_rad, 1e-9);
    EXPECT_NEAR(a.pitch_rad, b.pitch_rad, 1e-9);
    EXPECT_NEAR(a.yaw_rad, b.yaw_rad, 1e-9);
  }
}

TEST(Ptu, TiltMinus90LooksStraightDownWithImageTopForward) {
  const Eigen::Matrix3d r = rotation_body_from_ptu({0, deg_to_rad(-90)});
  expect_vec(r * Eigen::Vector3d::UnitX(), {0, 0, 1});   // optical axis down
  expect_vec(r * Eigen::Vector3d::UnitY(), {0, 1, 0});   // image right = right wing
  expect_vec(r * Eigen::Vector3d::UnitZ(), {-1, 0, 0});  // image bottom = aft, so image top = forward
}

TEST(Ptu, PanTurnsRight) {
  expect_vec(rotation_body_from_ptu({deg_to_rad(90), 0}) * Eigen::Vector3d::UnitX(), {0, 1, 0});
}

TEST(Ptu, PositiveTiltLooksUp) {
  const double t = deg_to_rad(20);
  expect_vec(rotation_body_from_ptu({0, t}) * Eigen::Vector3d::UnitX(), {std::cos(t), 0, -std::sin(t)});
}

TEST(CameraFrame, OpticalAxesMapToThePapersCameraAxes) {
  const Eigen::Matrix3d r = rotation_camera_from_optical();
  expect_vec(r * Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitX());  // optical axis = camera X
  expect_vec(r * Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY());  // image right
  expect_vec(r * Eigen::Vector3d::UnitY(), Eigen::Vector3d::UnitZ());  // image down
  EXPECT_NEAR(r.determinant(), 1.0, kEps);
}

TEST(CameraPose, Eq5ChainAndLeverArms) {
  VehiclePose vehicle;
  vehicle.position_ned_m = {10, 20, -50};
  vehicle.attitude = {0, 0, deg_to_rad(90)};  // heading east
  CameraMounting mount;
  mount.ptu_position_body_m = {1.0, 0.0, 0.5};  // PTU 1 m ahead of and 0.5 m below the reference
  mount.camera_offset_ptu_m = {0.0, 0.2, 0.0};  // camera 0.2 m to the right on the PTU head
  const CameraPose pose = camera_pose(vehicle, {0, deg_to_rad(-90)}, mount);
  expect_vec(pose.optical_axis_ned(), {0, 0, 1});
  // body forward = east, body right = south; PTU head Y stays the body Y for a pure tilt.
  expect_vec(pose.position_ned_m, {10 - 0.2, 20 + 1.0, -50 + 0.5});
}

TEST(CameraPose, MountingMisalignmentRotatesTheAxis) {
  CameraMounting mount;
  mount.rotation_ptu_from_camera = Eigen::AngleAxisd(deg_to_rad(1), Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const CameraPose pose = camera_pose({}, {}, mount);
  expect_vec(pose.optical_axis_ned(), {std::cos(deg_to_rad(1)), std::sin(deg_to_rad(1)), 0});
}

// A world-frame gimbal (DJI's Gimbal{Roll,Pitch,Yaw}Degree), checked by hand: its yaw is a
// heading whatever the airframe does, pitch -90 is nadir with the image top towards the heading.
TEST(Gimbal, NadirLooksDownWithTheImageTopTowardsTheHeading) {
  VehiclePose v;
  v.attitude = {deg_to_rad(3), deg_to_rad(-2), deg_to_rad(40)};  // the airframe does not matter
  const CameraPose pose = camera_pose_from_gimbal(v, {0, deg_to_rad(-90), 0}, {});
  expect_vec(pose.optical_axis_ned(), {0, 0, 1});
  expect_vec(pose.rotation_ned_from_camera * Eigen::Vector3d::UnitY(), {0, 1, 0});   // image right: east
  expect_vec(pose.rotation_ned_from_camera * Eigen::Vector3d::UnitZ(), {-1, 0, 0});  // image down: south
}

TEST(Gimbal, ObliqueAxisIsTheHeadingAndTheDepression) {
  // The H20N still: pitch -32.9, yaw -106.6 (west-south-west, looking down 32.9 deg).
  const double p = deg_to_rad(-32.9), y = deg_to_rad(-106.6);
  const CameraPose pose = camera_pose_from_gimbal({}, {0, p, y}, {});
  expect_vec(pose.optical_axis_ned(), {std::cos(p) * std::cos(y), std::cos(p) * std::sin(y), -std::sin(p)});
  EXPECT_NEAR(pose.optical_axis_ned().x(), -0.2399, 1e-4);
  EXPECT_NEAR(pose.optical_axis_ned().y(), -0.8046, 1e-4);
  EXPECT_NEAR(pose.optical_axis_ned().z(), 0.5432, 1e-4);
  // Roll turns the image about the optical axis: at roll 90 (level, north) image right is down.
  const CameraPose rolled = camera_pose_from_gimbal({}, {deg_to_rad(90), 0, 0}, {});
  expect_vec(rolled.optical_axis_ned(), {1, 0, 0});
  expect_vec(rolled.rotation_ned_from_camera * Eigen::Vector3d::UnitY(), {0, 0, 1});
}

TEST(Gimbal, EqualsAPtuOnALevelVehicleAlongTheHeading) {
  const double yaw = deg_to_rad(123.4), pitch = deg_to_rad(-57.0);
  VehiclePose level;
  level.attitude = {0, 0, yaw};
  const CameraPose ptu = camera_pose(level, {0, pitch}, {});
  const CameraPose gimbal = camera_pose_from_gimbal(level, {0, pitch, yaw}, {});
  EXPECT_LT((ptu.rotation_ned_from_camera - gimbal.rotation_ned_from_camera).norm(), kEps);
  // Lever arms: the gimbal's centre rides on the airframe, the camera's offset on the gimbal head.
  VehiclePose v;
  v.position_ned_m = {5, 6, -30};
  v.attitude = {0, 0, deg_to_rad(90)};  // heading east
  CameraMounting mount;
  mount.ptu_position_body_m = {1.0, 0.0, 0.5};
  mount.camera_offset_ptu_m = {0.0, 0.2, 0.0};  // on the head, to the image's right
  const CameraPose at = camera_pose_from_gimbal(v, {0, deg_to_rad(-90), 0}, mount);  // gimbal heading north
  expect_vec(at.position_ned_m, {5, 6 + 1.0 + 0.2, -30 + 0.5});
  EXPECT_THROW(validate_gimbal({0, deg_to_rad(-95), 0}, "gimbal"), InputError);
  EXPECT_THROW(validate_gimbal({std::nan(""), 0, 0}, "gimbal"), InputError);
}

TEST(ValidateAttitude, RejectsNaNAndPitchBeyond90) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  try {
    validate_attitude({0, nan, 0}, "state.attitude");
    FAIL() << "NaN pitch accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("state.attitude.pitch"), std::string::npos) << e.what();
  }
  try {
    validate_attitude({0, deg_to_rad(91), 0}, "state.attitude");
    FAIL() << "pitch 91 deg accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("exceeds 90"), std::string::npos) << e.what();
  }
  EXPECT_THROW(validate_attitude({nan, 0, 0}, "a"), InputError);
  EXPECT_THROW(validate_ptu({0, nan}, "ptu"), InputError);
  EXPECT_NO_THROW(validate_attitude({0.1, deg_to_rad(90), 3.0}, "a"));
}

}  // namespace
}  // namespace sar::geo
