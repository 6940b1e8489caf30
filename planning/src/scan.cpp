// The scan planner: sweep model from the camera, boustrophedon cells, per-cell sweep direction,
// cell order, split among vehicles by scan time, transits through PathPlanner.
#include "sar/planning/scan.hpp"

#include <algorithm>
#include <map>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>

#include "decomposition.hpp"
#include "sar/geo/error.hpp"
#include "sar/geo/ground.hpp"
#include "sar/geo/numbers.hpp"
#include "sar/geo/projection.hpp"

namespace bg = boost::geometry;

namespace sar::planning {

using detail::rotate;

// ---------------------------------------------------------------------------------------------
// Sweep model

namespace {

// Along-track interval of the footprint at lateral position `right` (x), or nothing.
std::optional<std::pair<double, double>> chord(const std::vector<geo::PointEN>& ring, double right) {
  double lo = 1e300, hi = -1e300;
  for (std::size_t i = 0; i + 1 < ring.size(); ++i) {
    const auto& a = ring[i];
    const auto& b = ring[i + 1];
    if ((a.x() - right) * (b.x() - right) > 0 || a.x() == b.x()) continue;
    const double f = (right - a.x()) / (b.x() - a.x());
    const double y = a.y() + f * (b.y() - a.y());
    lo = std::min(lo, y);
    hi = std::max(hi, y);
  }
  if (lo > hi) return std::nullopt;
  return std::make_pair(lo, hi);
}

}  // namespace

SweepModel sweep_model(const geo::Camera& camera, const geo::PtuAngles& ptu,
                       const geo::CameraMounting& mounting, const VehicleSpec& vehicle,
                       const ScanConfig& config) {
  if (!(vehicle.altitude_m > 0)) throw InputError("vehicle " + vehicle.id + ": altitude_m must be positive");
  geo::VehiclePose pose;
  pose.position_ned_m = {0.0, 0.0, -vehicle.altitude_m};
  const geo::CameraPose camera_pose = geo::camera_pose(pose, ptu, mounting);
  const double max_range_m = 20.0 * vehicle.altitude_m;
  const geo::Plane ground = geo::Plane::level(0.0);
  // The part of the frame where the detector credits time in view: inset as it insets (pixels at
  // the frame centre's sampling distance, detection::observed_footprint).
  const Eigen::Vector2d centre_px(0.5 * (camera.width_px() - 1), 0.5 * (camera.height_px() - 1));
  const auto sampling = geo::ground_sampling(camera, camera_pose, centre_px, ground);
  const double inset_px = sampling ? config.frame_inset_m / sampling->mean_m_per_px() : 0.0;
  if (!(inset_px < 0.45 * std::min(camera.width_px(), camera.height_px())))
    throw InputError(
        "vehicle " + vehicle.id + ": at " + geo::format_number(vehicle.altitude_m) +
        " m the thermal frame covers about " +
        geo::format_number(sampling ? sampling->mean_m_per_px() * camera.width_px() : 0.0) +
        " m of ground across, too little for the detector's frame inset of " +
        geo::format_number(config.frame_inset_m) +
        " m a side (half a colour window and the position margin): fly higher or give a wider lens");
  const geo::Polygon footprint =
      geo::footprint_on_plane(camera, camera_pose, ground, 16, max_range_m, inset_px);
  SweepModel m;
  for (const auto& p : footprint.outer()) {
    if (std::hypot(p.x(), p.y()) > 0.99 * max_range_m)
      throw InputError("camera: with this PTU pointing the view reaches the horizon; point it further down");
    m.footprint_track.push_back(p);  // yaw 0: east is right, north is forward
  }
  // How far the airframe's lean moves the view's centre on the ground (forward under pitch, sideways
  // under roll): the outer lines and the line ends keep that much in hand. (The frame's edges move
  // up to a tenth more at 50 deg of view: a body within about half a metre of the upwind edge may
  // still go unseen at the full lean.)
  if (const geo::GroundHit level = geo::locate_on_plane(camera, camera_pose, centre_px, ground)) {
    const double lean_rad = config.lean_margin_deg * M_PI / 180.0;
    for (const double sign : {-1.0, 1.0}) {
      for (const bool pitch : {true, false}) {
        geo::VehiclePose leaning = pose;
        (pitch ? leaning.attitude.pitch_rad : leaning.attitude.roll_rad) = sign * lean_rad;
        const geo::GroundHit hit =
            geo::locate_on_plane(camera, geo::camera_pose(leaning, ptu, mounting), centre_px, ground);
        if (!hit || hit.range_m > max_range_m)
          throw InputError(
              "vehicle " + vehicle.id + ": leaned " + geo::format_number(config.lean_margin_deg) +
              " deg (scan.lean_margin_deg), the camera at this PTU pointing looks to the horizon: "
              "point it further down or plan for less lean");
        const double shift_m = (hit.point_ned_m - level.point_ned_m).head<2>()[pitch ? 0 : 1];
        double& margin = pitch ? m.edge_margin_along_m : m.edge_margin_across_m;
        margin = std::max(margin, std::abs(shift_m));
      }
    }
  }
  double rmin = 1e300, rmax = -1e300;
  for (const auto& p : m.footprint_track) {
    rmin = std::min(rmin, p.x());
    rmax = std::max(rmax, p.x());
  }
  constexpr int kSamples = 48;
  std::vector<double> r(kSamples), a(kSamples), b(kSamples);
  for (int k = 0; k < kSamples; ++k) {
    r[k] = rmin + (rmax - rmin) * (0.002 + 0.996 * k / (kSamples - 1));
    const auto c = chord(m.footprint_track, r[k]);
    a[k] = c ? c->first : 0.0;
    b[k] = c ? c->second : 0.0;
  }
  const double t_obs = config.min_observation_s * (1.0 + config.observation_margin);
  double best_rate = 0.0;
  for (int i = 0; i < kSamples; ++i) {
    double lo = -1e300, hi = 1e300;
    for (int j = i; j < kSamples; ++j) {
      lo = std::max(lo, a[j]);
      hi = std::min(hi, b[j]);
      const double width = r[j] - r[i];
      if (width <= 0 || hi <= lo) continue;
      // Without extension a line ends on the area's edge, so the point there must stay in view
      // for the whole observation time on the near side of the vehicle alone.
      const bool can_end_on_edge = lo < 0 && hi > 0;
      const double reach = (config.extend_lines || !can_end_on_edge) ? hi - lo : std::min(hi, -lo);
      const double speed = std::min(vehicle.max_speed_mps, reach / t_obs);
      const double rate = width * speed;
      if (rate > best_rate) {
        best_rate = rate;
        m.usable_width_m = width;
        m.lateral_offset_m = -(r[i] + r[j]) / 2;  // left of the track
        m.along_min_m = lo;
        m.along_max_m = hi;
        m.scan_speed_mps = speed;
      }
    }
  }
  if (best_rate <= 0) throw InputError("camera: the footprint on the ground is empty");
  const double need = m.scan_speed_mps * t_obs;
  m.extend_end_m = (m.along_min_m < 0 ? std::max(0.0, need - m.along_max_m) : 0.0) + m.edge_margin_along_m;
  m.extend_start_m = (m.along_max_m > 0 ? std::max(0.0, need + m.along_min_m) : 0.0) + m.edge_margin_along_m;
  m.line_spacing_m = m.usable_width_m * (1.0 - config.side_overlap);
  return m;
}

// ---------------------------------------------------------------------------------------------
// Cells and lines

namespace {

constexpr double kInfinity = std::numeric_limits<double>::infinity();
constexpr double kEdgeGap_m = 0.05;  // line ends stay this far off no-fly edges

struct Line {  // in a rotated frame: a track at height v from u0 to u1 (before extension)
  double v_center, u0, u1;
};

struct CellPlan {
  double angle = 0.0;  // the cell's sweep direction (counter-clockwise from east)
  std::vector<Line> lines;
  double time_s = 0.0;
};

struct Estimator {
  const SweepModel& sweep;
  const VehicleSpec& vehicle;
  const PathPlanner& planner;  // which lines can be flown
  bool shortest_sweeps;        // ScanConfig::shortest_sweeps
  double turn_s() const {
    return sweep.scan_speed_mps / vehicle.max_accel_mps2 + M_PI / (vehicle.max_yaw_rate_dps * M_PI / 180.0);
  }
};

// The line of the strip [lo, hi] at `centre`, extended to cover the whole strip. When that line
// would cross a no-fly zone (a notch in the cell reaches into the strip), the strip is split and
// each half gets its own line, so that no part of it is left to a line that cannot be flown.
void strip_lines(const geo::Polygon& cell_rotated, double lo, double hi, double centre, double angle,
                 const Estimator& e, int depth, std::vector<Line>& out) {
  geo::Box env;
  bg::envelope(cell_rotated, env);
  geo::MultiPolygon strip;
  bg::intersection(cell_rotated, geo::Box({env.min_corner().x() - 1, lo}, {env.max_corner().x() + 1, hi}),
                   strip);
  if (strip.empty() || bg::area(strip) < 1e-6) return;
  geo::Box se;
  bg::envelope(strip, se);
  const Line line{centre, se.min_corner().x(), se.max_corner().x()};
  // The lean's share of the extension is clipped where it meets a no-fly zone (clip_line); the
  // rest is what the speed counts on, so a line that cannot fly it is split.
  const double ext = std::max(e.sweep.extend_start_m, e.sweep.extend_end_m) - e.sweep.edge_margin_along_m;
  bool flyable = true;
  for (double dir : {1.0, -1.0}) {
    const double v = centre - dir * e.sweep.lateral_offset_m;
    flyable = flyable && e.planner.segment_free(rotate(geo::PointEN{line.u0 - ext, v}, -angle),
                                                rotate(geo::PointEN{line.u1 + ext, v}, -angle));
  }
  if (flyable || hi - lo < 2.0 || depth >= 5) {
    out.push_back(line);
    return;
  }
  const double mid = 0.5 * (lo + hi);
  strip_lines(cell_rotated, lo, mid, 0.5 * (lo + mid), angle, e, depth + 1, out);
  strip_lines(cell_rotated, mid, hi, 0.5 * (mid + hi), angle, e, depth + 1, out);
}

std::vector<Line> lines_for(const geo::Polygon& cell_rotated, double angle, const Estimator& e) {
  const SweepModel& sweep = e.sweep;
  geo::Box env;
  bg::envelope(cell_rotated, env);
  const double v_lo = env.min_corner().y(), v_hi = env.max_corner().y();
  // The outer lines keep the lean's shift in hand (a footprint moved downwind leaves the upwind
  // edge unseen), but never lie beyond the area's edges.
  const double depth = v_hi - v_lo, width = std::max(sweep.usable_width_m - 2 * sweep.edge_margin_across_m,
                                                     0.5 * sweep.usable_width_m);
  // A footprint of millimetres (an absurd focal length, a camera at the ground) would ask for
  // millions of lines; no vehicle flies that many.
  constexpr double kMostLines = 20'000;
  const double lines_needed = depth > width ? std::ceil((depth - width) / sweep.line_spacing_m - 1e-9) + 1 : 1;
  if (!(lines_needed <= kMostLines))
    throw InputError("camera: its footprint is " + geo::format_number(sweep.usable_width_m) +
                     " m wide, so a " + std::to_string(depth) + " m wide area would need " +
                     std::to_string(lines_needed) + " scan lines (at most " +
                     std::to_string(static_cast<int>(kMostLines)) + ")");
  const int n = static_cast<int>(lines_needed);
  std::vector<double> centres(n);
  for (int k = 0; k < n; ++k)
    centres[k] = n == 1 ? (v_lo + v_hi) / 2 : v_lo + width / 2 + k * (depth - width) / (n - 1);
  std::vector<Line> lines;
  for (int k = 0; k < n; ++k) {
    const double lo = k == 0 ? v_lo - 1e-6 : (centres[k - 1] + centres[k]) / 2;
    const double hi = k == n - 1 ? v_hi + 1e-6 : (centres[k] + centres[k + 1]) / 2;
    strip_lines(cell_rotated, lo, hi, centres[k], angle, e, 0, lines);
  }
  return lines;
}

double cell_time(const std::vector<Line>& lines, const Estimator& e) {
  double length = 0.0;
  for (const auto& l : lines) length += l.u1 - l.u0 + e.sweep.extend_start_m + e.sweep.extend_end_m;
  for (std::size_t k = 1; k < lines.size(); ++k)
    length += std::abs(lines[k].v_center - lines[k - 1].v_center);
  return length / e.sweep.scan_speed_mps + lines.size() * e.turn_s();
}

std::vector<double> edge_directions(const geo::Polygon& polygon) {
  std::vector<double> out;
  const auto& r = polygon.outer();
  for (std::size_t i = 0; i + 1 < r.size(); ++i) {
    const double dx = r[i + 1].x() - r[i].x(), dy = r[i + 1].y() - r[i].y();
    if (std::hypot(dx, dy) < 1.0) continue;
    double a = std::atan2(dy, dx);
    a = std::fmod(a + 2 * M_PI, M_PI);
    out.push_back(a);
  }
  return out;
}

double sweep_length(const std::vector<Line>& lines, const SweepModel& sweep) {
  double length = 0.0;
  for (const auto& l : lines) length += l.u1 - l.u0 + sweep.extend_start_m + sweep.extend_end_m;
  return length;
}

// The best sweep direction for one cell (given in the world frame), among the decomposition's
// direction and the cell's own edge directions for which it stays monotone: the fastest, except
// that a direction within 2 % of its time (the estimate's precision) but with a shorter sweep
// length wins, as it flies less overlap twice (with ScanConfig::shortest_sweeps, the shortest
// sweep length wins outright).
CellPlan plan_cell(const geo::Polygon& cell_world, double decomposition_angle, const Estimator& e) {
  std::vector<double> candidates = {decomposition_angle};
  for (double a : edge_directions(cell_world)) candidates.push_back(a);
  std::vector<CellPlan> options;
  for (std::size_t i = 0; i < candidates.size(); ++i) {
    const geo::Polygon rotated = rotate(cell_world, candidates[i]);
    if (i > 0 && !detail::is_horizontally_monotone(rotated)) continue;
    std::vector<Line> lines = lines_for(rotated, candidates[i], e);
    const double t = cell_time(lines, e);
    options.push_back({candidates[i], std::move(lines), t});
  }
  double fastest = std::numeric_limits<double>::infinity();
  for (const auto& o : options) fastest = std::min(fastest, o.time_s);
  const CellPlan* best = nullptr;
  for (const auto& o : options)
    if (o.time_s <= (e.shortest_sweeps ? kInfinity : 1.02) * fastest &&
        (!best || sweep_length(o.lines, e.sweep) < sweep_length(best->lines, e.sweep) - 1e-6))
      best = &o;
  return *best;
}

// A cell flown one way: its polyline of sweeps and connections in the world frame.
struct CellTour {
  std::vector<geo::PointEN> points;
  std::vector<SegmentKind> kinds;  // per segment
  geo::PointEN entry() const { return points.front(); }
  geo::PointEN exit() const { return points.back(); }
};

CellTour tour(const CellPlan& cell, const SweepModel& sweep, bool reverse_order, bool first_forward) {
  CellTour t;
  const std::size_t n = cell.lines.size();
  for (std::size_t k = 0; k < n; ++k) {
    const Line& l = cell.lines[reverse_order ? n - 1 - k : k];
    const bool forward = (k % 2 == 0) == first_forward;
    const double dir = forward ? 1.0 : -1.0;
    const double v = l.v_center - dir * sweep.lateral_offset_m;
    const double s = forward ? l.u0 - sweep.extend_start_m : l.u1 + sweep.extend_start_m;
    const double f = forward ? l.u1 + sweep.extend_end_m : l.u0 - sweep.extend_end_m;
    if (!t.points.empty()) t.kinds.push_back(SegmentKind::Connect);
    t.points.push_back(rotate(geo::PointEN{s, v}, -cell.angle));
    t.kinds.push_back(SegmentKind::Sweep);
    t.points.push_back(rotate(geo::PointEN{f, v}, -cell.angle));
  }
  return t;
}

double dist(const geo::PointEN& a, const geo::PointEN& b) { return bg::distance(a, b); }

// Order of cells and the way each is flown, minimising transit from `home` and back: exact
// (Held-Karp over cells x 4 ways) up to 9 cells, nearest-neighbour with 2-opt beyond.
std::vector<std::pair<std::size_t, int>> order_cells(const std::vector<std::array<CellTour, 4>>& tours,
                                                     const geo::PointEN& home) {
  const std::size_t n = tours.size();
  std::vector<std::pair<std::size_t, int>> order;
  if (n == 0) return order;
  auto cost_from_home = [&](std::size_t c, int w) { return dist(home, tours[c][w].entry()); };
  auto cost = [&](std::size_t c0, int w0, std::size_t c1, int w1) {
    return dist(tours[c0][w0].exit(), tours[c1][w1].entry());
  };
  if (n <= 9) {
    const std::size_t states = std::size_t{1} << n;
    const double inf = std::numeric_limits<double>::infinity();
    std::vector<double> best(states * n * 4, inf);
    std::vector<int> prev(states * n * 4, -1);
    auto idx = [n](std::size_t mask, std::size_t c, int w) { return (mask * n + c) * 4 + w; };
    for (std::size_t c = 0; c < n; ++c)
      for (int w = 0; w < 4; ++w) best[idx(std::size_t{1} << c, c, w)] = cost_from_home(c, w);
    for (std::size_t mask = 1; mask < states; ++mask)
      for (std::size_t c = 0; c < n; ++c) {
        if (!(mask & (std::size_t{1} << c))) continue;
        for (int w = 0; w < 4; ++w) {
          const double here = best[idx(mask, c, w)];
          if (here == inf) continue;
          for (std::size_t d = 0; d < n; ++d) {
            if (mask & (std::size_t{1} << d)) continue;
            for (int v = 0; v < 4; ++v) {
              const std::size_t next = idx(mask | (std::size_t{1} << d), d, v);
              const double c2 = here + cost(c, w, d, v);
              if (c2 < best[next]) {
                best[next] = c2;
                prev[next] = static_cast<int>(idx(mask, c, w));
              }
            }
          }
        }
      }
    double total = inf;
    std::size_t at = 0;
    for (std::size_t c = 0; c < n; ++c)
      for (int w = 0; w < 4; ++w) {
        const std::size_t i = idx(states - 1, c, w);
        const double t = best[i] + dist(tours[c][w].exit(), home);
        if (t < total) {
          total = t;
          at = i;
        }
      }
    for (int i = static_cast<int>(at); i >= 0; i = prev[i]) order.emplace_back((i / 4) % n, i % 4);
    std::reverse(order.begin(), order.end());
    return order;
  }
  std::vector<bool> used(n, false);
  geo::PointEN at = home;
  for (std::size_t k = 0; k < n; ++k) {
    double best = std::numeric_limits<double>::infinity();
    std::pair<std::size_t, int> pick{0, 0};
    for (std::size_t c = 0; c < n; ++c)
      for (int w = 0; w < 4 && !used[c]; ++w)
        if (const double d = dist(at, tours[c][w].entry()); d < best) {
          best = d;
          pick = {c, w};
        }
    used[pick.first] = true;
    order.push_back(pick);
    at = tours[pick.first][pick.second].exit();
  }
  return order;
}

struct PartPlan {
  std::vector<CellPlan> cells;
  std::vector<std::array<CellTour, 4>> tours;
  std::vector<std::pair<std::size_t, int>> order;
  double estimate_s = 0.0;  // flight time with straight transits
  int lines = 0;
};

PartPlan plan_part(const geo::MultiPolygon& part_world, double angle, const SweepModel& sweep,
                   const VehicleSpec& vehicle, const geo::PointEN& home, const PathPlanner& planner,
                   bool shortest_sweeps) {
  PartPlan p;
  const Estimator e{sweep, vehicle, planner, shortest_sweeps};
  const auto cells_rotated = detail::boustrophedon_cells(rotate(part_world, angle));
  for (const auto& cr : cells_rotated) {
    CellPlan cell = plan_cell(rotate(cr, -angle), angle, e);
    if (cell.lines.empty()) continue;
    p.lines += static_cast<int>(cell.lines.size());
    p.estimate_s += cell.time_s;
    p.tours.push_back({tour(cell, sweep, false, true), tour(cell, sweep, false, false),
                       tour(cell, sweep, true, true), tour(cell, sweep, true, false)});
    p.cells.push_back(std::move(cell));
  }
  p.order = order_cells(p.tours, home);
  geo::PointEN at = home;
  double transit = 0.0;
  for (const auto& [c, w] : p.order) {
    transit += dist(at, p.tours[c][w].entry());
    at = p.tours[c][w].exit();
  }
  transit += dist(at, home);
  p.estimate_s += transit / vehicle.max_speed_mps + 2 * vehicle.altitude_m / vehicle.climb_rate_mps;
  return p;
}

// Sweep directions worth trying for the whole area: east and north, and the directions of its
// edges (to the degree), longest total edge length first, at most kMaxAngles: an outline of
// thousands of short edges would otherwise make each degree a whole plan to try.
std::vector<double> candidate_angles(const geo::MultiPolygon& region) {
  constexpr std::size_t kMaxAngles = 12;
  struct Bin {
    double total_m = 0, longest_m = 0, angle = 0;  // the bin's direction: its longest edge's
  };
  std::map<int, Bin> by_degree;
  auto add = [&](const geo::Polygon::ring_type& r) {
    for (std::size_t i = 0; i + 1 < r.size(); ++i) {
      const double dx = r[i + 1].x() - r[i].x(), dy = r[i + 1].y() - r[i].y(), len = std::hypot(dx, dy);
      if (len < 1.0) continue;
      const double a = std::fmod(std::atan2(dy, dx) + 2 * M_PI, M_PI);
      Bin& b = by_degree[static_cast<int>(std::lround(a * 180 / M_PI)) % 180];
      b.total_m += len;
      if (len > b.longest_m) b.longest_m = len, b.angle = a;
    }
  };
  for (const auto& polygon : region) {
    add(polygon.outer());
    for (const auto& ring : polygon.inners()) add(ring);
  }
  std::vector<Bin> ranked;
  for (const auto& [deg, b] : by_degree) ranked.push_back(b);
  std::sort(ranked.begin(), ranked.end(), [](const Bin& a, const Bin& b) { return a.total_m > b.total_m; });
  std::vector<double> out = {0.0, M_PI / 2};
  for (const Bin& b : ranked) {
    if (out.size() >= kMaxAngles + 2) break;
    bool dup = false;
    for (double o : out) {
      const double d = std::fmod(std::abs(b.angle - o), M_PI);
      dup = dup || std::min(d, M_PI - d) < M_PI / 180;
    }
    if (!dup) out.push_back(b.angle);
  }
  return out;
}

// Area of the region left of u = cut in the rotated frame.
double area_left_of(const geo::MultiPolygon& rotated, const geo::Box& env, double cut) {
  geo::MultiPolygon left;
  bg::intersection(
      rotated,
      geo::Box({env.min_corner().x() - 1, env.min_corner().y() - 1}, {cut, env.max_corner().y() + 1}), left);
  return bg::area(left);
}

geo::MultiPolygon slab(const geo::MultiPolygon& rotated, const geo::Box& env, double u0, double u1,
                       double angle) {
  geo::MultiPolygon part;
  bg::intersection(rotated, geo::Box({u0, env.min_corner().y() - 1}, {u1, env.max_corner().y() + 1}), part);
  geo::MultiPolygon cleaned;
  for (auto& p : part)
    if (bg::area(p) > 1e-3) cleaned.push_back(p);
  return rotate(cleaned, -angle);
}

geo::PointEN local_point(const geo::LocalFrame& frame, const geo::Geodetic& g) {
  const Eigen::Vector3d ned = frame.to_ned(g);
  return {ned.y(), ned.x()};
}

void append_path(Route& route, PathPlanner& planner, const geo::PointEN& to, double speed, SegmentKind kind,
                 const std::string& what) {
  const geo::PointEN from = route.points.back();
  const PlannedPath path = planner.plan(from, to);
  if (!path) throw InputError(what + ": " + path.reason);
  route.append(path.points, speed, kind);
}

// Moves a line end that touches a no-fly zone (a line meeting a zone's edge head-on ends on it,
// and a change of frame can put it a rounding error inside) a few centimetres back along the line.
geo::PointEN nudge_off(geo::PointEN p, const geo::PointEN& toward, const PathPlanner& planner) {
  const double length = bg::distance(p, toward);
  if (length < 1e-9) return p;
  const double dx = (toward.x() - p.x()) / length, dy = (toward.y() - p.y()) / length;
  for (int i = 0; i < 20 && (!planner.is_free(p) || bg::distance(p, planner.obstacles()) < kEdgeGap_m); ++i)
    p = {p.x() + kEdgeGap_m * dx, p.y() + kEdgeGap_m * dy};
  return p;
}

// The part of a sweep line outside the no-fly zones that contains its middle (a line may only
// have been extended into one), its ends kept off the zones' edges.
std::vector<geo::PointEN> clip_line(geo::PointEN a, geo::PointEN b, const PathPlanner& planner) {
  if (!planner.obstacles().empty()) {
    a = nudge_off(a, b, planner);
    b = nudge_off(b, a, planner);
  }
  if (planner.segment_free(a, b)) return {a, b};
  bg::model::multi_linestring<bg::model::linestring<geo::PointEN>> pieces;
  bg::difference(bg::model::linestring<geo::PointEN>{a, b}, planner.obstacles(), pieces);
  const geo::PointEN mid{(a.x() + b.x()) / 2, (a.y() + b.y()) / 2};
  for (const auto& piece : pieces)
    if (piece.size() >= 2 && bg::distance(mid, piece) < 1e-6) {
      const geo::PointEN s = nudge_off(piece.front(), piece.back(), planner);
      const geo::PointEN e = nudge_off(piece.back(), piece.front(), planner);
      if (planner.segment_free(s, e)) return {s, e};
    }
  return {};
}

}  // namespace

// ---------------------------------------------------------------------------------------------

namespace {

std::size_t vertices(const geo::MultiPolygon& mp) {
  std::size_t n = 0;
  for (const auto& p : mp) {
    n += p.outer().size();
    for (const auto& r : p.inners()) n += r.size();
  }
  return n;
}

// An outline traced at centimetre steps (a GIS export) carries thousands of vertices the scan
// cannot use and the decomposition pays for: grown by kSimplify_m, then simplified by it, the
// shape still covers the original (an area is scanned a little beyond its edge, a no-fly zone
// kept a little farther off). Refused beyond kMaxVertices even so.
geo::MultiPolygon workable(const geo::MultiPolygon& mp, const char* what) {
  constexpr std::size_t kSimplifyFrom = 500, kMaxVertices = 2000;
  constexpr double kSimplify_m = 0.5;
  if (vertices(mp) <= kSimplifyFrom) return mp;
  geo::MultiPolygon grown, simple;
  bg::buffer(mp, grown, bg::strategy::buffer::distance_symmetric<double>(kSimplify_m),
             bg::strategy::buffer::side_straight(), bg::strategy::buffer::join_miter(4.0),
             bg::strategy::buffer::end_flat(), bg::strategy::buffer::point_circle(8));
  bg::simplify(grown, simple, kSimplify_m);
  bg::correct(simple);
  if (vertices(simple) > kMaxVertices)
    throw InputError(std::string(what) + ": " + std::to_string(vertices(mp)) + " vertices, still " +
                     std::to_string(vertices(simple)) + " simplified to " + std::to_string(kSimplify_m) +
                     " m; at most " + std::to_string(kMaxVertices) + " can be planned");
  return simple;
}

}  // namespace

ScanPlan plan_scan(const ScanProblem& problem_in, const ScanConfig& config) {
  const auto t0 = std::chrono::steady_clock::now();
  if (problem_in.vehicles.empty()) throw InputError("vehicles: at least one vehicle is needed");
  if (!(config.min_observation_s > 0))
    throw InputError("min_observation_s (--min-observation-s) is " +
                     geo::format_number(config.min_observation_s) +
                     ": a scan plan needs a positive time in view (its speed is the footprint over it)");
  ScanProblem problem = problem_in;
  problem.area = workable(problem_in.area, "area");
  problem.no_fly = workable(problem_in.no_fly, "no-fly zones");
  ScanPlan plan;
  bg::difference(problem.area, problem.no_fly, plan.free_area);
  const double free_area = bg::area(plan.free_area);
  if (free_area < 1.0) throw InputError("area: nothing left to search outside the no-fly zones");

  std::vector<geo::PointEN> homes, extent;
  for (const auto& v : problem.vehicles) homes.push_back(local_point(problem.frame, v.home));
  extent = homes;
  geo::Box area_env;
  bg::envelope(problem.area, area_env);
  extent.push_back(area_env.min_corner());
  extent.push_back(area_env.max_corner());
  PathPlanner planner(problem.no_fly, extent, config.paths);
  for (std::size_t i = 0; i < homes.size(); ++i)
    if (!planner.is_free(homes[i]))
      throw InputError("vehicle " + problem.vehicles[i].id + ": home lies inside a no-fly zone");

  std::vector<SweepModel> sweeps;
  for (const auto& v : problem.vehicles)
    sweeps.push_back(sweep_model(problem.camera, problem.ptu, problem.mounting, v, config));

  // The split direction: the one a single vehicle would scan fastest.
  double angle = 0.0, best = std::numeric_limits<double>::infinity();
  int single_lines = 1;
  for (double a : candidate_angles(plan.free_area)) {
    const PartPlan p = plan_part(plan.free_area, a, sweeps[0], problem.vehicles[0], homes[0], planner,
                                 config.shortest_sweeps);
    if (p.estimate_s < best - 1e-6) {
      best = p.estimate_s;
      angle = a;
      single_lines = std::max(1, p.lines);
    }
  }
  plan.sweep_direction_deg = std::fmod(90.0 - angle * 180.0 / M_PI + 360.0, 180.0);

  // Split across the sweep lines into slabs of equal estimated flight time: every vehicle keeps
  // full-length lines of its own, so the total sweep length stays that of one vehicle.
  // No more vehicles than one vehicle's lines: slabs narrower than a line would put helicopters
  // side by side a few metres apart at one height. The ones nearest the area fly; the rest stay
  // on the ground (no route).
  const std::size_t n_all = problem.vehicles.size();
  std::vector<std::size_t> nearest(n_all);
  std::iota(nearest.begin(), nearest.end(), 0);
  std::stable_sort(nearest.begin(), nearest.end(), [&](std::size_t a, std::size_t b) {
    return bg::distance(homes[a], plan.free_area) < bg::distance(homes[b], plan.free_area);
  });
  nearest.resize(std::min(n_all, static_cast<std::size_t>(single_lines)));
  const geo::MultiPolygon rotated = rotate(plan.free_area, angle);
  geo::Box env;
  bg::envelope(rotated, env);
  struct Split {
    double makespan_s = std::numeric_limits<double>::infinity();
    std::vector<geo::MultiPolygon> parts;
    std::vector<PartPlan> plans;
  };
  // The area split among the `n` vehicles nearest it, their slabs' shares balanced on the estimates.
  auto split_among = [&](std::size_t n) {
    const std::vector<std::size_t> flying(nearest.begin(), nearest.begin() + static_cast<std::ptrdiff_t>(n));
    std::vector<std::size_t> by_position = flying;  // the flying vehicles left to right along u
    std::sort(by_position.begin(), by_position.end(), [&](std::size_t a, std::size_t b) {
      return rotate(homes[a], angle).x() < rotate(homes[b], angle).x();
    });
    std::vector<double> share(n, 1.0 / static_cast<double>(n));
    std::vector<geo::MultiPolygon> parts(n_all);
    std::vector<PartPlan> part_plans(n_all);
    Split best{std::numeric_limits<double>::infinity(), parts, part_plans};
    for (int iteration = 0; iteration < (n == 1 ? 1 : 8); ++iteration) {
      double u_prev = env.min_corner().x() - 1, cumulative = 0.0;
      for (std::size_t k = 0; k < n; ++k) {
        double u_next = env.max_corner().x() + 1;
        cumulative += share[k];
        if (k + 1 < n) {  // bisection on the area to the left of the cut
          double lo = env.min_corner().x(), hi = env.max_corner().x();
          for (int it = 0; it < 40; ++it) {
            const double mid = 0.5 * (lo + hi);
            (area_left_of(rotated, env, mid) < cumulative * free_area ? lo : hi) = mid;
          }
          u_next = 0.5 * (lo + hi);
        }
        const std::size_t v = by_position[k];
        parts[v] = slab(rotated, env, u_prev, u_next, angle);
        part_plans[v] = plan_part(parts[v], angle, sweeps[v], problem.vehicles[v], homes[v], planner,
                                  config.shortest_sweeps);
        u_prev = u_next;
      }
      double worst = 0.0, mean = 0.0;
      for (const std::size_t v : flying) {
        worst = std::max(worst, part_plans[v].estimate_s);
        mean += part_plans[v].estimate_s / static_cast<double>(n);
      }
      if (worst < best.makespan_s) best = {worst, parts, part_plans};
      if (worst / mean < 1.01) break;
      for (std::size_t k = 0; k < n; ++k)
        share[k] *= std::pow(mean / std::max(1.0, part_plans[by_position[k]].estimate_s), 0.8);
      const double sum = std::accumulate(share.begin(), share.end(), 0.0);
      for (double& s : share) s /= sum;
    }
    return best;
  };
  // One more vehicle flies only if the search ends sooner with it: one far from the area would
  // spend longer getting there than it saves the others (a 6 km trip to help with a 1 km scan).
  // From all of them down (where every one helps, two splits are planned).
  Split chosen = split_among(nearest.size());
  for (std::size_t n = nearest.size(); n > 1; --n) {
    Split fewer = split_among(n - 1);
    if (chosen.makespan_s < 0.99 * fewer.makespan_s) break;
    chosen = std::move(fewer);
  }
  const std::vector<geo::MultiPolygon>& best_parts = chosen.parts;
  const std::vector<PartPlan>& best_plans = chosen.plans;

  // Routes: home -> cells in order (sweeps and connections) -> home, transits through OMPL.
  for (std::size_t v = 0; v < n_all; ++v) {
    const VehicleSpec& spec = problem.vehicles[v];
    const PartPlan& part = best_plans[v];
    VehicleScan scan;
    scan.vehicle_id = spec.id;
    scan.sweep = sweeps[v];
    scan.assigned = best_parts[v];
    scan.cells = static_cast<int>(part.cells.size());
    scan.lines = part.lines;
    Route& route = scan.route;
    route.points.push_back(homes[v]);
    const double scan_speed = sweeps[v].scan_speed_mps;
    bool started = false;
    for (const auto& [c, w] : part.order) {
      const CellTour& t = part.tours[c][w];
      for (std::size_t i = 0; i + 1 < t.points.size(); i += 2) {
        const std::vector<geo::PointEN> line = clip_line(t.points[i], t.points[i + 1], planner);
        if (line.empty()) continue;
        const SegmentKind to_line = started && i > 0 ? SegmentKind::Connect : SegmentKind::Transit;
        append_path(route, planner, line.front(),
                    to_line == SegmentKind::Transit ? spec.max_speed_mps : scan_speed, to_line,
                    "vehicle " + spec.id + ": transit");
        if (!started) {
          scan.scan_start = route.points.size() - 1;
          started = true;
        }
        route.append(line, scan_speed, SegmentKind::Sweep);
        scan.scan_end = route.points.size() - 1;
      }
    }
    if (started)
      append_path(route, planner, homes[v], spec.max_speed_mps, SegmentKind::Transit,
                  "vehicle " + spec.id + ": return");
    MotionLimits limits{spec.max_accel_mps2, spec.max_yaw_rate_dps};
    const Timing timing(route, limits);
    scan.flight_time_s =
        started ? timing.duration_s() + 2 * spec.altitude_m / spec.climb_rate_mps : 0.0;  // idle: stays home
    scan.scan_time_s =
        started ? timing.arrival_s()[scan.scan_end] - timing.arrival_s()[scan.scan_start] : 0.0;
    plan.metrics.route_length_m += route.length_m();
    plan.metrics.sweep_length_m += route.length_m(SegmentKind::Sweep);
    plan.metrics.nominal_sweep_m += bg::area(scan.assigned) / sweeps[v].line_spacing_m;
    plan.metrics.max_flight_time_s = std::max(plan.metrics.max_flight_time_s, scan.flight_time_s);
    // A plan the vehicle cannot fly is no plan: it would come down before it is home.
    if (!(scan.flight_time_s <= spec.endurance_s))
      throw InputError("vehicle " + spec.id + ": its scan takes " + std::to_string(static_cast<long>(scan.flight_time_s)) +
                       " s from take-off to landing, its endurance_s is " + std::to_string(static_cast<long>(spec.endurance_s)) +
                       " s: add vehicles, or search a smaller area");
    plan.vehicles.push_back(std::move(scan));
  }
  plan.metrics.free_area_m2 = free_area;
  plan.metrics.sweep_ratio = plan.metrics.sweep_length_m / plan.metrics.nominal_sweep_m;
  plan.metrics.plan_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return plan;
}

}  // namespace sar::planning
