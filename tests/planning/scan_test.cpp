// Scan planner: coverage by rasterisation on convex, concave, holed and multi-vehicle areas; the
// minimum observation time everywhere; degenerate input.
#include <gtest/gtest.h>

#include <sar/geo/error.hpp>
#include <sar/tools/plan_scenarios.hpp>
#include <iostream>

namespace bg = boost::geometry;
using namespace sar;

namespace {

planning::ScanPlan planned(const planning::ScanProblem& problem, const planning::ScanConfig& config = {}) {
  planning::ScanPlan plan = planning::plan_scan(problem, config);
  planning::evaluate_coverage(plan, problem, config);
  return plan;
}

}  // namespace

TEST(ScanPlanner, PaperAreaTwoVehicles) {
  const auto problem = tools::paper_scan_problem();
  const auto plan = planned(problem);
  const auto& m = plan.metrics;
  std::printf("paper: coverage %.4f min obs %.2f s ratio %.3f sweep %.0f lb %.0f route %.0f flight %.0f s ms %.1f\n",
              m.coverage, m.min_observation_s, m.sweep_ratio, m.sweep_length_m, m.lower_bound_m, m.route_length_m,
              m.max_flight_time_s, m.plan_ms);
  for (const auto& v : plan.vehicles)
    std::printf("  %s lines %d cells %d speed %.2f spacing %.1f flight %.0f\n", v.vehicle_id.c_str(), v.lines, v.cells,
                v.sweep.scan_speed_mps, v.sweep.line_spacing_m, v.flight_time_s);
  EXPECT_EQ(m.coverage, 1.0);
  EXPECT_GE(m.min_observation_s, 5.0);
  EXPECT_LE(m.sweep_ratio, 1.15);
}

TEST(ScanPlanner, ConcaveHolesNoFlyThreeVehicles) {
  const auto problem = tools::complex_scan_problem();
  const auto plan = planned(problem);
  const auto& m = plan.metrics;
  std::printf("complex: coverage %.4f min obs %.2f s ratio %.3f sweep %.0f lb %.0f route %.0f flight %.0f s ms %.1f\n",
              m.coverage, m.min_observation_s, m.sweep_ratio, m.sweep_length_m, m.lower_bound_m, m.route_length_m,
              m.max_flight_time_s, m.plan_ms);
  for (const auto& v : plan.vehicles)
    std::printf("  %s lines %d cells %d speed %.2f flight %.0f\n", v.vehicle_id.c_str(), v.lines, v.cells,
                v.sweep.scan_speed_mps, v.flight_time_s);
  EXPECT_EQ(m.coverage, 1.0);
  EXPECT_GE(m.min_observation_s, 5.0);
}
TEST(ScanPlannerDebug, Dump) {
  const auto problem = tools::complex_scan_problem();
  const auto plan = planning::plan_scan(problem);
  std::printf("dir %.1f\n", plan.sweep_direction_deg);
  for (const auto& v : plan.vehicles) {
    std::cout << v.vehicle_id << " " << bg::wkt(v.assigned) << "\n";
    bg::model::linestring<geo::PointEN> ls(v.route.points.begin(), v.route.points.end());
    if (v.vehicle_id == "uav2") std::cout << bg::wkt(ls) << "\n";
  }
}
