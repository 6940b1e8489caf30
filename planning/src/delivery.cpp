// Delivery: all-pairs legs through one PathPlanner (one PRM* roadmap serves every query), then a
// small vehicle-routing search (best insertion, then relocate and swap until nothing improves).
#include "sar/planning/delivery.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "sar/geo/error.hpp"

namespace sar::planning {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Legs between the base (index 0) and bodies (1 + i).
struct Legs {
  std::vector<std::vector<PlannedPath>> path;  // path[a][b], a < b planned, b > a reversed
  const PlannedPath& get(std::size_t a, std::size_t b) const { return path[std::min(a, b)][std::max(a, b)]; }
  std::vector<geo::PointEN> points(std::size_t a, std::size_t b) const {
    std::vector<geo::PointEN> p = get(a, b).points;
    if (a > b) std::reverse(p.begin(), p.end());
    return p;
  }
};

double leg_time(const std::vector<geo::PointEN>& points, const VehicleSpec& v) {
  Route r;
  r.append(points, v.max_speed_mps, SegmentKind::Delivery);
  return Timing(r, MotionLimits{v.max_accel_mps2, v.max_yaw_rate_dps}).duration_s();
}

using Schedule = std::vector<std::vector<std::vector<std::size_t>>>;  // vehicle -> trips -> bodies (node ids)

struct Evaluator {
  const DeliveryProblem& problem;
  const DeliveryConfig& config;
  std::vector<std::vector<std::vector<double>>> time;  // per vehicle, node x node

  double climb_s(const VehicleSpec& v) const { return v.altitude_m / v.climb_rate_mps; }

  double trip_duration(std::size_t v, const std::vector<std::size_t>& trip) const {
    const VehicleSpec& s = problem.vehicles[v];
    double t = 2 * climb_s(s);
    std::size_t at = 0;
    for (std::size_t b : trip) {
      t += time[v][at][b] + s.drop_time_s;
      at = b;
    }
    return t + time[v][at][0];
  }

  // Cost of a schedule; infinite when a trip breaks a capacity or endurance limit.
  double cost(const Schedule& schedule) const {
    double makespan = 0.0, weighted = 0.0;
    for (std::size_t v = 0; v < schedule.size(); ++v) {
      const VehicleSpec& s = problem.vehicles[v];
      double t = 0.0;
      for (const auto& trip : schedule[v]) {
        if (trip.empty()) continue;
        if (static_cast<int>(trip.size()) > s.packages_per_trip) return kInf;
        if (trip_duration(v, trip) > s.endurance_s) return kInf;
        double u = t + climb_s(s);
        std::size_t at = 0;
        for (std::size_t b : trip) {
          u += time[v][at][b] + s.drop_time_s;
          makespan = std::max(makespan, u);
          weighted += problem.bodies[b - 1].p_body * u;
          at = b;
        }
        t += trip_duration(v, trip) + s.reload_time_s;
      }
    }
    return makespan + config.certainty_weight * weighted;
  }
};

// Best place for one body: any position of any trip of any vehicle, or a new trip.
double insert_best(Schedule& schedule, std::size_t body, const Evaluator& eval) {
  double best = kInf;
  std::size_t bv = 0, bt = 0, bp = 0;
  for (std::size_t v = 0; v < schedule.size(); ++v) {
    for (std::size_t t = 0; t <= schedule[v].size(); ++t) {
      const bool fresh = t == schedule[v].size();
      if (fresh) schedule[v].emplace_back();
      auto& trip = schedule[v][t];
      for (std::size_t p = 0; p <= trip.size(); ++p) {
        trip.insert(trip.begin() + static_cast<std::ptrdiff_t>(p), body);
        const double c = eval.cost(schedule);
        if (c < best) {
          best = c;
          bv = v;
          bt = t;
          bp = p;
        }
        trip.erase(trip.begin() + static_cast<std::ptrdiff_t>(p));
      }
      if (fresh) schedule[v].pop_back();
    }
  }
  if (best == kInf) return kInf;
  if (bt == schedule[bv].size()) schedule[bv].emplace_back();
  schedule[bv][bt].insert(schedule[bv][bt].begin() + static_cast<std::ptrdiff_t>(bp), body);
  return best;
}

void drop_empty_trips(Schedule& schedule) {
  for (auto& trips : schedule)
    trips.erase(std::remove_if(trips.begin(), trips.end(), [](const auto& t) { return t.empty(); }),
                trips.end());
}

// Relocate (remove and re-insert best) and swap, until a pass improves nothing.
void improve(Schedule& schedule, const std::vector<std::size_t>& nodes, const Evaluator& eval,
             int max_passes) {
  double current = eval.cost(schedule);
  for (int pass = 0; pass < max_passes; ++pass) {
    bool improved = false;
    for (std::size_t body : nodes) {
      Schedule trial = schedule;
      for (auto& trips : trial)
        for (auto& trip : trips) trip.erase(std::remove(trip.begin(), trip.end(), body), trip.end());
      drop_empty_trips(trial);
      const double c = insert_best(trial, body, eval);
      if (c < current - 1e-9) {
        schedule = std::move(trial);
        current = c;
        improved = true;
      }
    }
    for (std::size_t i = 0; i < nodes.size(); ++i)
      for (std::size_t j = i + 1; j < nodes.size(); ++j) {
        Schedule trial = schedule;
        for (auto& trips : trial)
          for (auto& trip : trips)
            for (auto& b : trip) b = b == nodes[i] ? nodes[j] : b == nodes[j] ? nodes[i] : b;
        const double c = eval.cost(trial);
        if (c < current - 1e-9) {
          schedule = std::move(trial);
          current = c;
          improved = true;
        }
      }
    if (!improved) break;
  }
}

}  // namespace

DeliveryPlan plan_delivery(const DeliveryProblem& problem, const DeliveryConfig& config) {
  const auto t0 = std::chrono::steady_clock::now();
  if (problem.vehicles.empty()) throw InputError("vehicles: at least one vehicle is needed");
  // Every pair of bodies is a leg and every insertion tries every trip: 200 bodies plan in about
  // 3 s, 400 in 18 s, 1000 in minutes. A search confirms tens; hundreds are a map of false alarms.
  constexpr std::size_t kMostBodies = 250;
  if (problem.bodies.size() > kMostBodies)
    throw InputError("bodies: " + std::to_string(problem.bodies.size()) +
                     " to serve; a plan serves at most " + std::to_string(kMostBodies) +
                     " (is every location of the map a confirmed body?)");
  for (const auto& v : problem.vehicles) {
    if (v.packages_per_trip < 1)
      throw InputError("vehicle " + v.id + ": packages_per_trip must be at least 1");
    if (!(v.max_speed_mps > 0)) throw InputError("vehicle " + v.id + ": max_speed_mps must be positive");
  }
  std::vector<geo::PointEN> nodes = {problem.base};
  for (const auto& b : problem.bodies) nodes.push_back(b.position);
  PathPlanner planner(problem.no_fly, nodes, config.paths);
  if (!planner.is_free(problem.base)) throw InputError("base: lies inside a no-fly zone");

  DeliveryPlan plan;
  const std::size_t n = nodes.size();
  Legs legs;
  legs.path.assign(n, std::vector<PlannedPath>(n));
  std::vector<bool> reachable(n, true);
  for (std::size_t b = 1; b < n; ++b) {
    if (!planner.is_free(nodes[b])) {
      reachable[b] = false;
      plan.unreachable.push_back({b - 1, "inside a no-fly zone"});
      continue;
    }
    legs.path[0][b] = planner.plan(nodes[0], nodes[b]);
    ++plan.metrics.legs;
    if (!legs.path[0][b]) {
      reachable[b] = false;
      plan.unreachable.push_back({b - 1, "no path from the base: " + legs.path[0][b].reason});
    }
  }
  for (std::size_t a = 1; a < n; ++a)
    for (std::size_t b = a + 1; b < n; ++b) {
      if (!reachable[a] || !reachable[b]) continue;
      legs.path[a][b] = planner.plan(nodes[a], nodes[b]);
      ++plan.metrics.legs;
    }
  plan.metrics.ompl_legs = planner.ompl_queries();

  Evaluator eval{problem, config, {}};
  eval.time.assign(problem.vehicles.size(),
                   std::vector<std::vector<double>>(n, std::vector<double>(n, kInf)));
  for (std::size_t v = 0; v < problem.vehicles.size(); ++v)
    for (std::size_t a = 0; a < n; ++a)
      for (std::size_t b = 0; b < n; ++b)
        if (a == b)
          eval.time[v][a][b] = 0.0;
        else if (reachable[a] && reachable[b] && legs.get(a, b))
          eval.time[v][a][b] = leg_time(legs.points(a, b), problem.vehicles[v]);

  // Bodies no vehicle can serve even alone on one trip are reported, not planned.
  std::vector<std::size_t> servable;
  for (std::size_t b = 1; b < n; ++b) {
    if (!reachable[b]) continue;
    bool any = false;
    double shortest = kInf;
    for (std::size_t v = 0; v < problem.vehicles.size(); ++v) {
      const double d = eval.trip_duration(v, {b});
      shortest = std::min(shortest, d);
      any = any || d <= problem.vehicles[v].endurance_s;
    }
    if (any) {
      servable.push_back(b);
    } else {
      plan.unreachable.push_back({b - 1, "a round trip takes " + std::to_string(static_cast<int>(shortest)) +
                                             " s, longer than every vehicle's endurance"});
    }
  }
  std::stable_sort(servable.begin(), servable.end(), [&](std::size_t a, std::size_t b) {
    return problem.bodies[a - 1].p_body > problem.bodies[b - 1].p_body;
  });
  Schedule schedule(problem.vehicles.size());
  for (std::size_t b : servable)
    if (insert_best(schedule, b, eval) == kInf)
      plan.unreachable.push_back({b - 1, "cannot be added to any trip within capacity and endurance"});
  improve(schedule, servable, eval, config.max_passes);
  std::sort(plan.unreachable.begin(), plan.unreachable.end(),
            [](const auto& a, const auto& b) { return a.body < b.body; });

  // Materialise trips with their routes and times.
  for (std::size_t v = 0; v < problem.vehicles.size(); ++v) {
    const VehicleSpec& s = problem.vehicles[v];
    VehicleDelivery out;
    out.vehicle_id = s.id;
    double t = 0.0;
    for (const auto& bodies : schedule[v]) {
      if (bodies.empty()) continue;
      Trip trip;
      trip.start_s = t;
      double u = t + eval.climb_s(s);
      std::size_t at = 0;
      trip.route.points.push_back(problem.base);
      for (std::size_t b : bodies) {
        trip.route.append(legs.points(at, b), s.max_speed_mps, SegmentKind::Delivery);
        trip.drop_points.push_back(trip.route.points.size() - 1);
        u += eval.time[v][at][b] + s.drop_time_s;
        trip.served_s.push_back(u);
        trip.bodies.push_back(b - 1);
        plan.metrics.makespan_s = std::max(plan.metrics.makespan_s, u);
        ++plan.metrics.served;
        at = b;
      }
      trip.route.append(legs.points(at, 0), s.max_speed_mps, SegmentKind::Delivery);
      trip.end_s = t + eval.trip_duration(v, bodies);
      plan.metrics.total_length_m += trip.route.length_m();
      t = trip.end_s + s.reload_time_s;
      out.finish_s = trip.end_s;
      out.trips.push_back(std::move(trip));
    }
    plan.vehicles.push_back(std::move(out));
  }
  plan.metrics.plan_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return plan;
}

}  // namespace sar::planning
