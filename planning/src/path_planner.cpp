// OMPL behind PathPlanner: a 2-D real vector space bounded around the problem, an exact segment
// validator against the no-fly polygons (no discretisation, so no leg can clip a corner between
// checks), and seeded samplers so that a PRM* plan repeats exactly.
#include "sar/planning/path_planner.hpp"

#include <ompl/base/MotionValidator.h>
#include <ompl/base/SpaceInformation.h>
#include <ompl/base/objectives/PathLengthOptimizationObjective.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/datastructures/NearestNeighborsLinear.h>
#include <ompl/geometric/PathGeometric.h>
#include <ompl/geometric/PathSimplifier.h>
#include <ompl/geometric/planners/informedtrees/BITstar.h>
#include <ompl/geometric/planners/prm/PRMstar.h>
#include <ompl/geometric/planners/rrt/RRTstar.h>
#include <ompl/util/Console.h>

#include <cmath>

#include "sar/geo/error.hpp"

namespace bg = boost::geometry;
namespace ob = ompl::base;
namespace og = ompl::geometric;

namespace sar::planning {

std::string to_string(PathAlgorithm algorithm) {
  switch (algorithm) {
    case PathAlgorithm::PrmStar:
      return "prm_star";
    case PathAlgorithm::RrtStar:
      return "rrt_star";
    case PathAlgorithm::BitStar:
      return "bit_star";
  }
  throw InternalError("unknown PathAlgorithm");
}

PathAlgorithm path_algorithm_from_string(const std::string& name) {
  if (name == "prm_star") return PathAlgorithm::PrmStar;
  if (name == "rrt_star") return PathAlgorithm::RrtStar;
  if (name == "bit_star") return PathAlgorithm::BitStar;
  throw InputError("path planner '" + name + "' is not one of prm_star, rrt_star, bit_star");
}

double polyline_length_m(const std::vector<geo::PointEN>& points) {
  double length = 0.0;
  for (std::size_t i = 1; i < points.size(); ++i) length += bg::distance(points[i - 1], points[i]);
  return length;
}

namespace {

using Segment = bg::model::linestring<geo::PointEN>;

constexpr double kCornerOffset_m = 0.25;  // corner milestones sit this far outside the corner

// Obstacles with their boxes, so that most checks stop at a box test.
struct Obstacles {
  geo::MultiPolygon polygons;
  std::vector<geo::Box> boxes;

  bool point_free(const geo::PointEN& p) const {
    for (std::size_t i = 0; i < polygons.size(); ++i)
      if (bg::covered_by(p, boxes[i]) && bg::within(p, polygons[i])) return false;
    return true;
  }
  bool segment_free(const geo::PointEN& a, const geo::PointEN& b) const {
    const Segment s{a, b};
    geo::Box box;
    bg::envelope(s, box);
    for (std::size_t i = 0; i < polygons.size(); ++i) {
      if (!bg::intersects(box, boxes[i]) || !bg::intersects(s, polygons[i])) continue;
      // Touching the boundary is allowed; entering the interior is not.
      if (bg::relate(s, polygons[i], bg::de9im::mask("T********"))) return false;
    }
    return true;
  }
};

geo::PointEN to_point(const ob::State* s) {
  const auto* v = s->as<ob::RealVectorStateSpace::StateType>();
  return {v->values[0], v->values[1]};
}

class SegmentValidator : public ob::MotionValidator {
 public:
  SegmentValidator(const ob::SpaceInformationPtr& si, const Obstacles* obstacles)
      : ob::MotionValidator(si), obstacles_(obstacles) {}

  bool checkMotion(const ob::State* s1, const ob::State* s2) const override {
    const bool ok = obstacles_->segment_free(to_point(s1), to_point(s2));
    (ok ? valid_ : invalid_)++;
    return ok;
  }

  bool checkMotion(const ob::State* s1, const ob::State* s2,
                   std::pair<ob::State*, double>& last_valid) const override {
    if (checkMotion(s1, s2)) return true;
    const geo::PointEN a = to_point(s1), b = to_point(s2);
    double lo = 0.0, hi = 1.0;  // bisection on the free prefix
    for (int i = 0; i < 30; ++i) {
      const double mid = 0.5 * (lo + hi);
      const geo::PointEN m{a.x() + mid * (b.x() - a.x()), a.y() + mid * (b.y() - a.y())};
      (obstacles_->segment_free(a, m) ? lo : hi) = mid;
    }
    if (last_valid.first) si_->getStateSpace()->interpolate(s1, s2, lo, last_valid.first);
    last_valid.second = lo;
    return false;
  }

 private:
  const Obstacles* obstacles_;
};

// OMPL's samplers draw seeds from one process-wide sequence; these take theirs from the plan.
class SeededSampler : public ob::RealVectorStateSampler {
 public:
  SeededSampler(const ob::StateSpace* space, std::uint32_t seed) : ob::RealVectorStateSampler(space) {
    rng_.setLocalSeed(seed);
  }
};

class SeededSimplifier : public og::PathSimplifier {
 public:
  SeededSimplifier(const ob::SpaceInformationPtr& si, std::uint32_t seed) : og::PathSimplifier(si) {
    rng_.setLocalSeed(seed);
  }
};

// PRM* whose roadmap is grown to a fixed size in one thread (OMPL's solve() grows it for a time,
// in a second thread, so its result depends on the machine) and then queried by A*.
class Roadmap : public og::PRMstar {
 public:
  Roadmap(const ob::SpaceInformationPtr& si, std::uint32_t seed) : og::PRMstar(si) {
    rng_.setLocalSeed(seed);
    setNearestNeighbors<ompl::NearestNeighborsLinear>();  // exact and without its own RNG
    // OMPL 1.5 sets the distance only on a structure it made itself.
    nn_->setDistanceFunction([this](const Vertex a, const Vertex b) { return distanceFunction(a, b); });
  }

  // Adds fixed milestones (states are copied).
  void add_milestones(const std::vector<ob::State*>& states) {
    for (const ob::State* s : states) addMilestone(si_->cloneState(s));
  }

  void grow_to(unsigned milestones) {
    growRoadmap(
        ob::PlannerTerminationCondition([this, milestones] { return milestoneCount() >= milestones; }));
  }

  // @return the roadmap path, or nothing when start and goal are in different components.
  std::optional<og::PathGeometric> query(const ob::State* start, const ob::State* goal) {
    const Vertex s = addMilestone(si_->cloneState(start));
    const Vertex g = addMilestone(si_->cloneState(goal));
    if (!sameComponent(s, g)) return std::nullopt;
    const ob::PathPtr path = constructSolution(s, g);
    if (!path) return std::nullopt;
    return *path->as<og::PathGeometric>();
  }
};

}  // namespace

struct PathPlanner::Impl {
  PathPlannerConfig config;
  Obstacles obstacles;
  std::shared_ptr<ob::RealVectorStateSpace> space;
  ob::SpaceInformationPtr si;
  std::shared_ptr<Roadmap> roadmap;
  std::uint32_t sampler_count = 0;
  int ompl_queries = 0;

  Impl(const geo::MultiPolygon& no_fly, const std::vector<geo::PointEN>& extent, PathPlannerConfig cfg)
      : config(cfg) {
    ompl::msg::setLogLevel(ompl::msg::LOG_ERROR);  // its warnings are about planner names, not plans
    if (config.clearance_m > 0.0) {
      // Mitred joins keep the vertex count (and so every check) small; the result contains the
      // round-joined buffer, so the clearance holds everywhere.
      geo::MultiPolygon grown;
      bg::buffer(no_fly, grown, bg::strategy::buffer::distance_symmetric<double>(config.clearance_m),
                 bg::strategy::buffer::side_straight(), bg::strategy::buffer::join_miter(),
                 bg::strategy::buffer::end_flat(), bg::strategy::buffer::point_square());
      obstacles.polygons = grown;
    } else {
      obstacles.polygons = no_fly;
    }
    geo::Box bounds;
    bg::assign_inverse(bounds);
    for (const auto& polygon : obstacles.polygons) {
      geo::Box box;
      bg::envelope(polygon, box);
      obstacles.boxes.push_back(box);
      bg::expand(bounds, box);
    }
    for (const auto& p : extent) bg::expand(bounds, p);
    if (obstacles.polygons.empty() && extent.empty()) bounds = geo::Box({-1, -1}, {1, 1});

    space = std::make_shared<ob::RealVectorStateSpace>(2);
    ob::RealVectorBounds b(2);
    b.setLow(0, bounds.min_corner().x() - config.workspace_margin_m);
    b.setHigh(0, bounds.max_corner().x() + config.workspace_margin_m);
    b.setLow(1, bounds.min_corner().y() - config.workspace_margin_m);
    b.setHigh(1, bounds.max_corner().y() + config.workspace_margin_m);
    space->setBounds(b);
    const std::uint32_t seed = config.seed;
    std::uint32_t* count = &sampler_count;
    space->setStateSamplerAllocator([seed, count](const ob::StateSpace* s) -> ob::StateSamplerPtr {
      return std::make_shared<SeededSampler>(s, seed * 7919u + (*count)++);
    });
    si = std::make_shared<ob::SpaceInformation>(space);
    const Obstacles* obs = &obstacles;
    si->setStateValidityChecker([obs, this](const ob::State* s) {
      return space->satisfiesBounds(s) && obs->point_free(to_point(s));
    });
    si->setMotionValidator(std::make_shared<SegmentValidator>(si, obs));
    si->setup();
  }

  ob::ScopedState<> state(const geo::PointEN& p) const {
    ob::ScopedState<> s(space);
    s[0] = p.x();
    s[1] = p.y();
    return s;
  }

  // Shortest paths bend only at convex obstacle corners; a milestone just outside each one puts
  // every gap between obstacles into the roadmap, however narrow, which uniform samples miss.
  void add_corner_milestones() {
    std::vector<ob::State*> states;
    auto add_ring = [&](const auto& ring) {
      const std::size_t n = ring.size() - 1;  // closed ring
      if (n < 3) return;
      for (std::size_t i = 0; i < n; ++i) {
        const auto& p = ring[(i + n - 1) % n];
        const auto& q = ring[i];
        const auto& r = ring[(i + 1) % n];
        const Eigen::Vector2d a(q.x() - p.x(), q.y() - p.y()), b(r.x() - q.x(), r.y() - q.y());
        if (a.norm() < 1e-9 || b.norm() < 1e-9) continue;
        // Outward normals of a clockwise ring point left of the travel direction.
        const Eigen::Vector2d na = Eigen::Vector2d(-a.y(), a.x()).normalized();
        const Eigen::Vector2d nb = Eigen::Vector2d(-b.y(), b.x()).normalized();
        Eigen::Vector2d dir = na + nb;
        if (dir.norm() < 1e-9) continue;
        dir.normalize();
        const geo::PointEN c{q.x() + kCornerOffset_m * dir.x(), q.y() + kCornerOffset_m * dir.y()};
        ob::State* s = si->allocState();
        auto* v = s->as<ob::RealVectorStateSpace::StateType>();
        v->values[0] = c.x();
        v->values[1] = c.y();
        if (si->isValid(s))
          states.push_back(s);
        else
          si->freeState(s);
      }
    };
    for (const auto& polygon : obstacles.polygons) add_ring(polygon.outer());
    roadmap->add_milestones(states);
    for (ob::State* s : states) si->freeState(s);
  }

  std::optional<og::PathGeometric> roadmap_path(const ob::ScopedState<>& a, const ob::ScopedState<>& b) {
    if (!roadmap) {
      roadmap = std::make_shared<Roadmap>(si, config.seed);
      auto pdef = std::make_shared<ob::ProblemDefinition>(si);
      pdef->setOptimizationObjective(std::make_shared<ob::PathLengthOptimizationObjective>(si));
      roadmap->setProblemDefinition(pdef);
      roadmap->setup();
      add_corner_milestones();
      roadmap->grow_to(config.roadmap_milestones);
    }
    for (unsigned round = 0;; ++round) {
      if (auto path = roadmap->query(a.get(), b.get())) return path;
      if (round >= config.roadmap_growth_rounds) return std::nullopt;
      roadmap->grow_to(roadmap->milestoneCount() + config.roadmap_milestones);
    }
  }

  std::optional<og::PathGeometric> single_query_path(const ob::ScopedState<>& a, const ob::ScopedState<>& b) {
    ob::PlannerPtr planner;
    if (config.algorithm == PathAlgorithm::RrtStar)
      planner = std::make_shared<og::RRTstar>(si);
    else
      planner = std::make_shared<og::BITstar>(si);
    auto pdef = std::make_shared<ob::ProblemDefinition>(si);
    pdef->setStartAndGoalStates(a, b);
    pdef->setOptimizationObjective(std::make_shared<ob::PathLengthOptimizationObjective>(si));
    planner->setProblemDefinition(pdef);
    planner->setup();
    planner->solve(config.single_query_time_s);
    if (!pdef->hasExactSolution()) return std::nullopt;
    return *pdef->getSolutionPath()->as<og::PathGeometric>();
  }

  void simplify(og::PathGeometric& path) {
    SeededSimplifier simplifier(si, config.seed + static_cast<std::uint32_t>(ompl_queries));
    double before = path.length();
    for (unsigned round = 0; round < config.simplify_rounds; ++round) {
      simplifier.reduceVertices(path);
      simplifier.shortcutPath(path);
      simplifier.collapseCloseVertices(path);
      const double after = path.length();
      if (before - after < 1e-3) break;
      before = after;
    }
  }
};

PathPlanner::PathPlanner(const geo::MultiPolygon& no_fly, const std::vector<geo::PointEN>& extent,
                         PathPlannerConfig config)
    : impl_(std::make_unique<Impl>(no_fly, extent, config)) {}
PathPlanner::~PathPlanner() = default;

bool PathPlanner::is_free(const geo::PointEN& point) const { return impl_->obstacles.point_free(point); }
bool PathPlanner::segment_free(const geo::PointEN& a, const geo::PointEN& b) const {
  return impl_->obstacles.segment_free(a, b);
}
const geo::MultiPolygon& PathPlanner::obstacles() const { return impl_->obstacles.polygons; }
const PathPlannerConfig& PathPlanner::config() const { return impl_->config; }
int PathPlanner::ompl_queries() const { return impl_->ompl_queries; }

PlannedPath PathPlanner::plan(const geo::PointEN& from, const geo::PointEN& to) {
  PlannedPath out;
  if (!is_free(from)) {
    out.status = PathStatus::StartBlocked;
    out.reason = "the start lies inside a no-fly zone";
    return out;
  }
  if (!is_free(to)) {
    out.status = PathStatus::GoalBlocked;
    out.reason = "the goal lies inside a no-fly zone";
    return out;
  }
  if (segment_free(from, to)) {
    out.status = PathStatus::Found;
    out.points = {from, to};
    out.length_m = polyline_length_m(out.points);
    return out;
  }
  const auto a = impl_->state(from), b = impl_->state(to);
  if (!impl_->space->satisfiesBounds(a.get()) || !impl_->space->satisfiesBounds(b.get()))
    throw InternalError("path query outside the planner's workspace");
  ++impl_->ompl_queries;
  std::optional<og::PathGeometric> path = impl_->config.algorithm == PathAlgorithm::PrmStar
                                              ? impl_->roadmap_path(a, b)
                                              : impl_->single_query_path(a, b);
  if (!path) {
    out.status = PathStatus::NoPath;
    out.reason = "no collision-free path found by " + to_string(impl_->config.algorithm) +
                 " (the goal may be enclosed by no-fly zones)";
    return out;
  }
  impl_->simplify(*path);
  for (std::size_t i = 0; i < path->getStateCount(); ++i) out.points.push_back(to_point(path->getState(i)));
  out.status = PathStatus::Found;
  out.length_m = polyline_length_m(out.points);
  return out;
}

}  // namespace sar::planning
