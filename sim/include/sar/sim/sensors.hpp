// The error model at work: true vehicle state -> what the onboard computer measures (GPS without
// differential correction, attitude and PTU readings, their time offsets against the image), and
// the true camera's extra motion (vibration of the spring-mounted platform, mount misalignment).
#pragma once

#include <functional>
#include <random>

#include "sar/geo/rotation.hpp"
#include "sar/sim/world.hpp"

namespace sar::sim {

/// The vehicle as it really is at one instant.
struct TrueState {
  double t_s = 0.0;
  Eigen::Vector3d position_ned_m = Eigen::Vector3d::Zero();
  geo::Attitude attitude;
  geo::PtuAngles ptu;
};

/// What the platform reports with an image taken at t_s.
struct MeasuredState {
  double t_s = 0.0;  ///< the image's timestamp
  Eigen::Vector3d position_ned_m = Eigen::Vector3d::Zero();
  geo::Attitude attitude;
  geo::PtuAngles ptu;
};

/// One flight's error processes, seeded: the same seed and the same calls give the same errors.
class ErrorProcess {
 public:
  ErrorProcess(const ErrorModel& model, std::uint32_t seed);

  /// The measurement that goes with an image taken at t_image_s; `truth` gives the true state at
  /// any earlier time (the state estimate and the PTU reading are that much older). Calls must
  /// come in non-decreasing time.
  [[nodiscard]] MeasuredState measure(double t_image_s, const std::function<TrueState(double)>& truth);

  /// The current GPS bias (north, east) in metres: slowly varying, per flight.
  [[nodiscard]] Eigen::Vector2d gps_bias_ne_m() const { return bias_; }

  /// The camera mounting as it really is: the nominal one turned by the misalignment.
  [[nodiscard]] geo::CameraMounting true_mounting(const geo::CameraMounting& nominal) const;
  /// Extra rotation of the camera platform at t (vibration), to apply to the true PTU head.
  [[nodiscard]] Eigen::Matrix3d vibration(double t_s) const;

 private:
  void advance_bias(double t_s);
  ErrorModel m_;
  std::mt19937 rng_;
  std::normal_distribution<double> n01_{0.0, 1.0};
  Eigen::Vector2d bias_ = Eigen::Vector2d::Zero();
  double bias_t_s_ = 0.0;
  bool started_ = false;
  std::array<double, 3> vib_amp_rad_{}, vib_phase_{};
};

}  // namespace sar::sim
