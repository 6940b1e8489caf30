// PathPlanner (OMPL inside) and the route timing model.
#include <gtest/gtest.h>

#include <sar/geo/error.hpp>
#include <sar/planning/path_planner.hpp>
#include <sar/planning/route.hpp>

namespace bg = boost::geometry;
using namespace sar;

namespace {

geo::Polygon square(double e0, double n0, double e1, double n1) {
  return geo::make_polygon({{n0, e0}, {n1, e0}, {n1, e1}, {n0, e1}});
}

// A wall across the middle with the way round at its north end.
const geo::MultiPolygon kWall = {square(-10, -200, 10, 100)};
const std::vector<geo::PointEN> kExtent = {{-100, -100}, {100, 200}};

}  // namespace

TEST(PathPlanner, StraightWhenFree) {
  planning::PathPlanner planner(kWall, kExtent);
  const auto p = planner.plan({-50, 150}, {50, 150});
  ASSERT_TRUE(p);
  EXPECT_EQ(p.points.size(), 2u);
  EXPECT_DOUBLE_EQ(p.length_m, 100.0);
  EXPECT_EQ(planner.ompl_queries(), 0);
}

TEST(PathPlanner, AroundAWallNearTheShortestPath) {
  for (auto algorithm : {planning::PathAlgorithm::PrmStar, planning::PathAlgorithm::RrtStar,
                         planning::PathAlgorithm::BitStar}) {
    planning::PathPlannerConfig config;
    config.algorithm = algorithm;
    planning::PathPlanner planner(kWall, kExtent, config);
    const geo::PointEN a{-50, 0}, b{50, 0};
    const auto p = planner.plan(a, b);
    ASSERT_TRUE(p) << planning::to_string(algorithm);
    // Exact: over the wall's corners (-10, 100) and (10, 100).
    const double exact = 2 * std::hypot(40.0, 100.0) + 20.0;
    EXPECT_GE(p.length_m, exact - 1e-6);
    // PRM* with corner milestones is near-exact; the anytime planners get 50 ms and no corners.
    const double bound = algorithm == planning::PathAlgorithm::PrmStar ? 1.01 : 1.3;
    EXPECT_LE(p.length_m, bound * exact) << planning::to_string(algorithm);
    std::printf("%s: %.4f of the shortest\n", planning::to_string(algorithm).c_str(), p.length_m / exact);
    for (std::size_t i = 0; i + 1 < p.points.size(); ++i)
      EXPECT_TRUE(planner.segment_free(p.points[i], p.points[i + 1]));
    EXPECT_EQ(planner.ompl_queries(), 1);
  }
}

TEST(PathPlanner, ClearanceKeepsAwayFromTheWall) {
  planning::PathPlannerConfig config;
  config.clearance_m = 15.0;
  planning::PathPlanner planner(kWall, kExtent, config);
  const auto p = planner.plan({-50, 0}, {50, 0});
  ASSERT_TRUE(p);
  const bg::model::linestring<geo::PointEN> line(p.points.begin(), p.points.end());
  EXPECT_GE(bg::distance(line, kWall), 15.0 - 1e-6);
}

TEST(PathPlanner, BlockedEndsAndEnclosedGoals) {
  geo::MultiPolygon obstacles = kWall;
  obstacles.push_back(geo::make_polygon({{40, -80}, {80, -80}, {80, -40}, {40, -40}},
                                        {{{50, -70}, {70, -70}, {70, -50}, {50, -50}}}));
  planning::PathPlanner planner(obstacles, kExtent);
  EXPECT_EQ(planner.plan({0, 0}, {50, 0}).status, planning::PathStatus::StartBlocked);
  EXPECT_EQ(planner.plan({50, 0}, {0, -50}).status, planning::PathStatus::GoalBlocked);
  const auto enclosed = planner.plan({50, 0}, {-60, 60});  // inside the hole of the ring
  EXPECT_EQ(enclosed.status, planning::PathStatus::NoPath);
  EXPECT_FALSE(enclosed.reason.empty());
}

TEST(PathPlanner, SameSeedSamePath) {
  planning::PathPlanner a(kWall, kExtent), b(kWall, kExtent);
  const auto pa = a.plan({-50, 0}, {50, 0}), pb = b.plan({-50, 0}, {50, 0});
  ASSERT_EQ(pa.points.size(), pb.points.size());
  for (std::size_t i = 0; i < pa.points.size(); ++i) {
    EXPECT_EQ(pa.points[i].x(), pb.points[i].x());
    EXPECT_EQ(pa.points[i].y(), pb.points[i].y());
  }
}

TEST(PathPlanner, UnknownAlgorithmNameIsAnError) {
  EXPECT_EQ(planning::path_algorithm_from_string("bit_star"), planning::PathAlgorithm::BitStar);
  EXPECT_THROW((void)planning::path_algorithm_from_string("astar"), InputError);
}

TEST(RouteTiming, TrapezoidAndTriangleProfiles) {
  planning::Route r;
  r.append({{0, 0}, {0, 200}}, 10.0, planning::SegmentKind::Transit);
  // 10 s up to 10 m/s (50 m), 100 m cruise (10 s), 10 s down (50 m).
  EXPECT_NEAR(planning::Timing(r, {1.0, 30.0}).duration_s(), 30.0, 1e-9);
  planning::Route t;
  t.append({{0, 0}, {0, 50}}, 10.0, planning::SegmentKind::Transit);
  // Never reaches 10 m/s: a triangle to sqrt(50) m/s.
  EXPECT_NEAR(planning::Timing(t, {1.0, 30.0}).duration_s(), 2 * std::sqrt(50.0), 1e-9);
  const auto mid = planning::Timing(t, {1.0, 30.0}).at(std::sqrt(50.0));
  EXPECT_NEAR(mid.position.y(), 25.0, 1e-9);
  EXPECT_NEAR(mid.speed_mps, std::sqrt(50.0), 1e-9);
}

TEST(RouteTiming, SharpTurnsStopAndYaw) {
  planning::Route r;
  r.append({{0, 0}, {0, 200}, {200, 200}}, 10.0, planning::SegmentKind::Sweep);
  // Two 30 s segments, stopping at the corner, plus 90 deg at 30 deg/s.
  EXPECT_NEAR(planning::Timing(r, {1.0, 30.0}).duration_s(), 63.0, 1e-9);
  planning::Route gentle;
  gentle.append({{0, 0}, {0, 200}, {10, 400}}, 10.0, planning::SegmentKind::Transit);
  EXPECT_LT(planning::Timing(gentle, {1.0, 30.0}).duration_s(), 60.0);  // no stop for 3 deg
}
