// Time-parametrising routes: per segment a trapezoid (or triangle) between corner speeds, with a
// forward and a backward pass so that no segment asks for more deceleration than the limit.
#include "sar/planning/route.hpp"

#include <algorithm>
#include <cmath>

#include "sar/geo/error.hpp"

namespace bg = boost::geometry;

namespace sar::planning {

std::string to_string(SegmentKind kind) {
  switch (kind) {
    case SegmentKind::Transit:
      return "transit";
    case SegmentKind::Sweep:
      return "sweep";
    case SegmentKind::Connect:
      return "connect";
    case SegmentKind::Delivery:
      return "delivery";
  }
  throw InternalError("unknown SegmentKind");
}

void Route::append(const std::vector<geo::PointEN>& polyline, double speed_mps, SegmentKind kind) {
  for (const auto& p : polyline) {
    if (!points.empty() && bg::distance(points.back(), p) < 1e-6) continue;
    if (!points.empty()) segments.push_back({speed_mps, kind});
    points.push_back(p);
  }
}

double Route::length_m() const {
  double l = 0.0;
  for (std::size_t i = 0; i < segments.size(); ++i) l += bg::distance(points[i], points[i + 1]);
  return l;
}

double Route::length_m(SegmentKind kind) const {
  double l = 0.0;
  for (std::size_t i = 0; i < segments.size(); ++i)
    if (segments[i].kind == kind) l += bg::distance(points[i], points[i + 1]);
  return l;
}

namespace {

double heading_of(const geo::PointEN& a, const geo::PointEN& b) {
  return std::atan2(b.x() - a.x(), b.y() - a.y());  // east over north: clockwise from north
}

double turn_rad(double h0, double h1) {
  double d = std::fmod(std::abs(h1 - h0), 2 * M_PI);
  return d > M_PI ? 2 * M_PI - d : d;
}

}  // namespace

Timing::Timing(const Route& route, const MotionLimits& limits) : route_(&route) {
  const std::size_t n = route.segments.size();
  arrival_s_.assign(route.points.size(), 0.0);
  if (n == 0) return;
  const double a = limits.max_accel_mps2;
  std::vector<double> length(n), heading(n);
  for (std::size_t i = 0; i < n; ++i) {
    length[i] = bg::distance(route.points[i], route.points[i + 1]);
    heading[i] = heading_of(route.points[i], route.points[i + 1]);
  }
  // Corner speeds (point i between segments i-1 and i); stops at both ends of the route.
  std::vector<double> corner(n + 1, 0.0), hold(n + 1, 0.0);
  for (std::size_t i = 1; i < n; ++i) {
    const double turn = turn_rad(heading[i - 1], heading[i]);
    const double v = std::min(route.segments[i - 1].speed_mps, route.segments[i].speed_mps);
    if (turn > limits.corner_stop_deg * M_PI / 180.0) {
      corner[i] = 0.0;
      hold[i] = turn / (limits.max_yaw_rate_dps * M_PI / 180.0);
    } else {
      corner[i] = v * std::cos(turn);
    }
  }
  // Reachable corner speeds: forward (acceleration) and backward (deceleration) passes.
  for (std::size_t i = 1; i <= n; ++i)
    corner[i] = std::min(corner[i], std::sqrt(corner[i - 1] * corner[i - 1] + 2 * a * length[i - 1]));
  for (std::size_t i = n; i-- > 0;)
    corner[i] = std::min(corner[i], std::sqrt(corner[i + 1] * corner[i + 1] + 2 * a * length[i]));

  double t = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    t += hold[i];
    Profile p{};
    p.v0 = corner[i];
    p.v1 = corner[i + 1];
    p.accel = a;
    p.length = length[i];
    p.hold_s = hold[i];
    const double vmax = route.segments[i].speed_mps;
    // Peak speed of the triangle, capped at the segment's speed.
    const double vtri = std::sqrt(std::max(0.0, (2 * a * length[i] + p.v0 * p.v0 + p.v1 * p.v1) / 2));
    p.vpeak = std::max({std::min(vmax, vtri), p.v0, p.v1});
    p.t_acc = (p.vpeak - p.v0) / a;
    p.t_dec = (p.vpeak - p.v1) / a;
    const double d_acc = (p.vpeak * p.vpeak - p.v0 * p.v0) / (2 * a);
    const double d_dec = (p.vpeak * p.vpeak - p.v1 * p.v1) / (2 * a);
    p.t_cruise = p.vpeak > 0 ? std::max(0.0, length[i] - d_acc - d_dec) / p.vpeak : 0.0;
    p.start_s = t;
    t += p.t_acc + p.t_cruise + p.t_dec;
    profiles_.push_back(p);
    arrival_s_[i + 1] = t;
  }
}

Timing::Sample Timing::at(double t_s) const {
  Sample out;
  if (profiles_.empty()) {
    if (!route_->points.empty()) out.position = route_->points.front();
    return out;
  }
  std::size_t i = 0;
  while (i + 1 < profiles_.size() && t_s >= arrival_s_[i + 1]) ++i;
  const Profile& p = profiles_[i];
  double tau = std::clamp(t_s - p.start_s, 0.0, p.t_acc + p.t_cruise + p.t_dec);
  double s = 0.0, v = 0.0;
  if (tau < p.t_acc) {
    v = p.v0 + p.accel * tau;
    s = p.v0 * tau + 0.5 * p.accel * tau * tau;
  } else if (tau < p.t_acc + p.t_cruise) {
    const double d_acc = (p.vpeak * p.vpeak - p.v0 * p.v0) / (2 * p.accel);
    v = p.vpeak;
    s = d_acc + p.vpeak * (tau - p.t_acc);
  } else {
    const double d_acc = (p.vpeak * p.vpeak - p.v0 * p.v0) / (2 * p.accel);
    const double td = tau - p.t_acc - p.t_cruise;
    v = std::max(0.0, p.vpeak - p.accel * td);
    s = d_acc + p.vpeak * p.t_cruise + p.vpeak * td - 0.5 * p.accel * td * td;
  }
  s = std::clamp(s, 0.0, p.length);
  const auto& a = route_->points[i];
  const auto& b = route_->points[i + 1];
  const double f = p.length > 0 ? s / p.length : 0.0;
  out.position = {a.x() + f * (b.x() - a.x()), a.y() + f * (b.y() - a.y())};
  out.heading_rad = heading_of(a, b);
  out.speed_mps = v;
  out.segment = i;
  return out;
}

}  // namespace sar::planning
