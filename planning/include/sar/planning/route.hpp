// A vehicle's route in the local frame and how long it takes to fly: the one motion model the
// planner's metrics and the plan files share.
#pragma once

#include <string>
#include <vector>

#include "sar/geo/polygon.hpp"

namespace sar::planning {

/// What a route segment is for.
enum class SegmentKind {
  Transit,   ///< home <-> scan, between cells, base <-> body: sensor off, cruise speed
  Sweep,     ///< a scan line: sensor on, scan speed
  Connect,   ///< from one scan line to the next inside a cell: sensor on, scan speed
  Delivery,  ///< a leg of a delivery trip
};

[[nodiscard]] std::string to_string(SegmentKind kind);

/// Limits of the motion model (RMAX-like helicopter: it can stop and turn on the spot).
struct MotionLimits {
  double max_accel_mps2 = 1.5;     ///< along the path
  double max_yaw_rate_dps = 30.0;  ///< turning on the spot at a stop
  double corner_stop_deg = 30.0;   ///< heading changes above this stop the vehicle; below, speed
                                   ///< through the corner is scaled by cos(change)
};

/// A polyline with a speed and a kind per segment (segments[i] runs points[i] -> points[i+1]).
struct Route {
  struct Segment {
    double speed_mps = 0.0;
    SegmentKind kind = SegmentKind::Transit;
  };
  std::vector<geo::PointEN> points;  ///< x = east_m, y = north_m
  std::vector<Segment> segments;

  /// Appends a polyline (its first point joins the route's last point when they coincide).
  void append(const std::vector<geo::PointEN>& polyline, double speed_mps, SegmentKind kind);
  [[nodiscard]] double length_m() const;
  [[nodiscard]] double length_m(SegmentKind kind) const;
  [[nodiscard]] bool empty() const { return points.size() < 2; }
};

/// A route with times: trapezoidal speed profiles between corner speeds, stops for sharp turns
/// with the yaw time added.
class Timing {
 public:
  Timing(const Route& route, const MotionLimits& limits);

  /// Arrival time at each route point (s from the start).
  [[nodiscard]] const std::vector<double>& arrival_s() const { return arrival_s_; }
  [[nodiscard]] double duration_s() const { return arrival_s_.empty() ? 0.0 : arrival_s_.back(); }

  /// State at time t (clamped to the route).
  struct Sample {
    geo::PointEN position;
    double heading_rad = 0.0;  ///< direction of motion, clockwise from north
    double speed_mps = 0.0;
    std::size_t segment = 0;
  };
  [[nodiscard]] Sample at(double t_s) const;

 private:
  struct Profile {  // one segment: accelerate, cruise, decelerate
    double v0, v1, vpeak, t_acc, t_cruise, t_dec, accel, length, start_s, hold_s;
  };
  const Route* route_;
  std::vector<Profile> profiles_;
  std::vector<double> arrival_s_;
};

}  // namespace sar::planning
