// Collision-free paths in the horizontal plane around no-fly polygons, planned with OMPL. OMPL
// types stay in the .cpp: callers see points in the local frame (x = east_m, y = north_m).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "sar/geo/polygon.hpp"

namespace sar::planning {

/// Which OMPL planner answers a query.
enum class PathAlgorithm {
  PrmStar,  ///< one roadmap answers every query (multi-query); deterministic: the default
  RrtStar,  ///< single-query, anytime; runs for `single_query_time_s`
  BitStar,  ///< single-query, anytime; runs for `single_query_time_s`
};

[[nodiscard]] std::string to_string(PathAlgorithm algorithm);
/// Parses "prm_star", "rrt_star" or "bit_star" (sar::InputError otherwise).
[[nodiscard]] PathAlgorithm path_algorithm_from_string(const std::string& name);

struct PathPlannerConfig {
  PathAlgorithm algorithm = PathAlgorithm::PrmStar;
  double clearance_m = 0.0;            ///< no-fly polygons grown by this much before planning
  unsigned roadmap_milestones = 1000;  ///< PRM*: uniform samples added to the corner milestones
  unsigned roadmap_growth_rounds = 2;  ///< PRM*: extra rounds of that many when a query finds no path
  double single_query_time_s = 0.05;   ///< RRT* / BIT*: planning time per query
  unsigned simplify_rounds = 8;        ///< rounds of OMPL's vertex reduction + shortcutting
  std::uint32_t seed = 1;              ///< PRM*: the whole plan repeats exactly for one seed
  double workspace_margin_m = 300.0;   ///< sampling box = obstacles and query points grown by this
};

/// What became of one query.
enum class PathStatus {
  Found,         ///< `points` is collision-free from start to goal
  StartBlocked,  ///< the start lies inside a no-fly polygon
  GoalBlocked,   ///< the goal lies inside a no-fly polygon
  NoPath,        ///< no collision-free path was found (the goal may be enclosed)
};

struct PlannedPath {
  PathStatus status = PathStatus::NoPath;
  std::vector<geo::PointEN> points;  ///< start ... goal; empty unless Found
  double length_m = 0.0;
  std::string reason;  ///< why not Found, for the operator
  [[nodiscard]] explicit operator bool() const { return status == PathStatus::Found; }
};

/// Plans in the plane around fixed obstacles. Not thread-safe; one instance per planning job.
class PathPlanner {
 public:
  /// @param no_fly obstacles in the local frame; @param extent points the queries will use (they
  /// and the obstacles set the sampling box).
  PathPlanner(const geo::MultiPolygon& no_fly, const std::vector<geo::PointEN>& extent,
              PathPlannerConfig config = {});
  ~PathPlanner();
  PathPlanner(const PathPlanner&) = delete;
  PathPlanner& operator=(const PathPlanner&) = delete;

  /// A straight segment when it is free, else an OMPL path, simplified.
  [[nodiscard]] PlannedPath plan(const geo::PointEN& from, const geo::PointEN& to);

  /// Outside every obstacle's interior (the boundary is free: paths may graze a corner).
  [[nodiscard]] bool is_free(const geo::PointEN& point) const;
  /// The segment does not enter any obstacle's interior.
  [[nodiscard]] bool segment_free(const geo::PointEN& a, const geo::PointEN& b) const;
  /// The obstacles as planned around (grown by the clearance).
  [[nodiscard]] const geo::MultiPolygon& obstacles() const;
  [[nodiscard]] const PathPlannerConfig& config() const;
  /// How many queries needed OMPL (the rest were straight).
  [[nodiscard]] int ompl_queries() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Length of a polyline.
[[nodiscard]] double polyline_length_m(const std::vector<geo::PointEN>& points);

}  // namespace sar::planning
