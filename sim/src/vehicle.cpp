// Vehicle kinematics: speed along the path is planned so the vehicle can always stop where it
// must (v <= sqrt(2 a d)); the velocity vector turns toward the next waypoint within the
// acceleration limit; the nose follows the velocity within the yaw-rate limit.
#include "sar/sim/vehicle.hpp"

#include <algorithm>
#include <cmath>

namespace sar::sim {
namespace {

constexpr double kGravity = 9.80665;
constexpr double kGustTau_s = 3.0;
constexpr double kArrive_m = 0.5;

double wrap(double a) {
  while (a > M_PI) a -= 2 * M_PI;
  while (a < -M_PI) a += 2 * M_PI;
  return a;
}

}  // namespace

SimVehicle::SimVehicle(const Eigen::Vector3d& home_ned_m, std::vector<Waypoint> route, VehicleLimits limits,
                       Wind wind, std::uint32_t seed)
    : route_(std::move(route)), limits_(limits), wind_(wind), rng_(seed), ground_down_m_(home_ned_m.z()) {
  state_.position_ned_m = home_ned_m;
  state_.ptu = {0.0, -M_PI / 2};
  if (route_.empty())
    phase_ = Phase::Landed;
  else if (route_.size() > 1)
    state_.attitude.yaw_rad = std::atan2(route_[1].position_ned_m.y() - home_ned_m.y(),
                                         route_[1].position_ned_m.x() - home_ned_m.x());
}

bool SimVehicle::stops_at(std::size_t i) const {
  if (i + 1 >= route_.size() || route_[i].hold_s > 0) return true;
  const Eigen::Vector2d a =
      (route_[i].position_ned_m - (i ? route_[i - 1].position_ned_m : state_.position_ned_m)).head<2>();
  const Eigen::Vector2d b = (route_[i + 1].position_ned_m - route_[i].position_ned_m).head<2>();
  if (a.norm() < 1e-6 || b.norm() < 1e-6) return true;
  const double turn = std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0));
  return turn > limits_.corner_stop_deg * M_PI / 180.0;
}

double SimVehicle::stop_distance_speed(double distance_m) const {
  return std::sqrt(2.0 * limits_.max_accel_mps2 * std::max(0.0, distance_m));
}

void SimVehicle::update_attitude(const Eigen::Vector3d& accel, double dt_s) {
  // Gusts: first-order Gauss-Markov around the mean wind.
  const double a = std::exp(-dt_s / kGustTau_s);
  const double s = wind_.gust_sd_mps * std::sqrt(1 - a * a);
  gust_ = a * gust_ + Eigen::Vector2d(s * n01_(rng_), s * n01_(rng_));
  const double from = wind_.from_deg * M_PI / 180.0;
  const Eigen::Vector2d wind = -wind_.speed_mps * Eigen::Vector2d(std::cos(from), std::sin(from)) + gust_;
  // The rotor tilts its thrust to give the horizontal acceleration and to hold against the drag.
  const Eigen::Vector2d airspeed = velocity_.head<2>() - wind;
  const Eigen::Vector2d horizontal = accel.head<2>() + limits_.drag_per_s * airspeed;
  const double yaw = state_.attitude.yaw_rad;
  const double forward = std::cos(yaw) * horizontal.x() + std::sin(yaw) * horizontal.y();
  const double right = -std::sin(yaw) * horizontal.x() + std::cos(yaw) * horizontal.y();
  state_.attitude.pitch_rad = -std::atan2(forward, kGravity);  // nose down to go forward
  state_.attitude.roll_rad = std::atan2(right, kGravity);      // right wing down to go right
}

void SimVehicle::brake(double dt_s) {
  velocity_.z() = 0.0;
  const double v = velocity_.norm(), dv = limits_.max_accel_mps2 * dt_s;
  velocity_ = v > dv ? Eigen::Vector3d(velocity_ * (1.0 - dv / v)) : Eigen::Vector3d::Zero();
  state_.position_ned_m += velocity_ * dt_s;
}

void SimVehicle::step(double dt_s) {
  state_.t_s += dt_s;
  Eigen::Vector3d accel = Eigen::Vector3d::Zero();
  const Eigen::Vector3d previous_velocity = velocity_;
  switch (phase_) {
    case Phase::TakeOff: {
      const double target_down = route_.front().position_ned_m.z();
      velocity_ = {0.0, 0.0, -limits_.climb_rate_mps};
      state_.position_ned_m.z() =
          std::max(target_down, state_.position_ned_m.z() - limits_.climb_rate_mps * dt_s);
      if (state_.position_ned_m.z() <= target_down + 1e-9) {
        velocity_.setZero();
        phase_ = Phase::Cruise;
      }
      break;
    }
    case Phase::Cruise: {
      const Waypoint& w = route_[target_];
      const Eigen::Vector3d to = w.position_ned_m - state_.position_ned_m;
      const double distance = to.norm();
      if (distance < kArrive_m) {
        hold_left_s_ = w.hold_s;
        phase_ = w.hold_s > 0 ? Phase::Hold : Phase::Cruise;
        if (++target_ >= route_.size()) phase_ = Phase::Landing;
        break;
      }
      double speed = std::min(w.speed_mps, limits_.max_speed_mps);
      if (stops_at(target_)) speed = std::min(speed, stop_distance_speed(distance - kArrive_m / 2));
      const Eigen::Vector3d desired = to / distance * speed;
      Eigen::Vector3d dv = desired - velocity_;
      const double max_dv = limits_.max_accel_mps2 * dt_s;
      if (dv.norm() > max_dv) dv *= max_dv / dv.norm();
      velocity_ += dv;
      state_.position_ned_m += velocity_ * dt_s;
      // Nose along the horizontal velocity, within the yaw rate (not while nearly hovering).
      if (velocity_.head<2>().norm() > 0.3) {
        const double want = std::atan2(velocity_.y(), velocity_.x());
        const double max_turn = limits_.max_yaw_rate_dps * M_PI / 180.0 * dt_s;
        state_.attitude.yaw_rad = wrap(state_.attitude.yaw_rad +
                                       std::clamp(wrap(want - state_.attitude.yaw_rad), -max_turn, max_turn));
      }
      break;
    }
    case Phase::Hold:
      brake(dt_s);
      hold_left_s_ -= dt_s;
      if (hold_left_s_ <= 0) phase_ = Phase::Cruise;
      break;
    case Phase::Landing:
      if (velocity_.head<2>().norm() > 1e-9) {  // come to a stop first
        brake(dt_s);
        break;
      }
      velocity_ = {0.0, 0.0, limits_.climb_rate_mps};
      state_.position_ned_m.z() =
          std::min(ground_down_m_, state_.position_ned_m.z() + limits_.climb_rate_mps * dt_s);
      if (state_.position_ned_m.z() >= ground_down_m_) {
        velocity_.setZero();
        phase_ = Phase::Landed;
      }
      break;
    case Phase::Landed:
      break;
  }
  if (dt_s > 0) accel = (velocity_ - previous_velocity) / dt_s;
  accel.z() = 0.0;
  update_attitude(phase_ == Phase::Landed ? Eigen::Vector3d::Zero() : accel, dt_s);
  if (phase_ == Phase::Landed) state_.attitude.roll_rad = state_.attitude.pitch_rad = 0.0;
}

}  // namespace sar::sim
