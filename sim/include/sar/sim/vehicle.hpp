// A simulated helicopter (RMAX-like): take-off, waypoints at their speeds with acceleration and
// yaw-rate limits (stopping for sharp turns, hovering), landing; attitude from the acceleration
// and the air drag against the wind and its gusts. This is the truth the sensors measure.
#pragma once

#include <random>
#include <vector>

#include "sar/sim/sensors.hpp"
#include "sar/sim/world.hpp"

namespace sar::sim {

struct Waypoint {
  Eigen::Vector3d position_ned_m;  ///< local frame (down negative above the origin)
  double speed_mps = 5.0;          ///< speed on the way to this waypoint
  double hold_s = 0.0;             ///< hover here before going on
};

struct VehicleLimits {
  double max_speed_mps = 10.0;
  double max_accel_mps2 = 1.5;
  double max_yaw_rate_dps = 30.0;
  double climb_rate_mps = 2.0;
  double drag_per_s = 0.14;       ///< horizontal drag acceleration per m/s of airspeed (8 deg tilt at 10 m/s)
  double corner_stop_deg = 30.0;  ///< sharper turns stop at the waypoint
};

class SimVehicle {
 public:
  /// @param home on the ground; take-off climbs to the first waypoint's height, landing descends
  /// at the last waypoint's position.
  SimVehicle(const Eigen::Vector3d& home_ned_m, std::vector<Waypoint> route, VehicleLimits limits, Wind wind,
             std::uint32_t seed);

  /// Advances the simulation by dt_s (small: 0.01-0.04 s).
  void step(double dt_s);
  [[nodiscard]] const TrueState& state() const { return state_; }
  [[nodiscard]] Eigen::Vector3d velocity_ned_mps() const { return velocity_; }
  [[nodiscard]] bool landed() const { return phase_ == Phase::Landed; }
  /// Index of the waypoint being flown to (route.size() once landing).
  [[nodiscard]] std::size_t target() const { return target_; }

 private:
  enum class Phase { TakeOff, Cruise, Hold, Landing, Landed };
  double stop_distance_speed(double distance_m) const;
  bool stops_at(std::size_t i) const;
  void update_attitude(const Eigen::Vector3d& accel, double dt_s);
  void brake(double dt_s);  // horizontal deceleration at the limit, to a stop

  std::vector<Waypoint> route_;
  VehicleLimits limits_;
  Wind wind_;
  std::mt19937 rng_;
  double ground_down_m_;
  std::normal_distribution<double> n01_{0.0, 1.0};
  Eigen::Vector2d gust_ = Eigen::Vector2d::Zero();
  TrueState state_;
  Eigen::Vector3d velocity_ = Eigen::Vector3d::Zero();
  Phase phase_ = Phase::TakeOff;
  std::size_t target_ = 0;
  double hold_left_s_ = 0.0;
};

}  // namespace sar::sim
