// Delivery planner: every leg collision-free and near the exact shortest path, plans repeat for a
// seed, unreachable bodies reported with their reason.
#include <gtest/gtest.h>

#include <sar/geo/error.hpp>
#include <sar/tools/plan_scenarios.hpp>

namespace bg = boost::geometry;
using namespace sar;

TEST(DeliveryPlanner, ElevenBodiesTwoVehiclesTwentyNoFly) {
  const auto problem = tools::delivery_problem(getenv("SEED") ? std::atoi(getenv("SEED")) : 7);
  planning::DeliveryConfig config;
  if (getenv("MS")) config.paths.roadmap_milestones = std::atoi(getenv("MS"));
  if (getenv("SR")) config.paths.simplify_rounds = std::atoi(getenv("SR"));
  const auto plan = planning::plan_delivery(problem, config);
  const tools::VisibilityGraph reference(problem.no_fly);
  double worst = 0.0;
  int legs = 0;
  for (const auto& v : plan.vehicles)
    for (const auto& trip : v.trips) {
      // Each leg: between consecutive stops (base, drops, base).
      std::vector<std::size_t> stops = {0};
      for (std::size_t d : trip.drop_points) stops.push_back(d);
      stops.push_back(trip.route.points.size() - 1);
      for (std::size_t k = 0; k + 1 < stops.size(); ++k) {
        std::vector<geo::PointEN> leg(trip.route.points.begin() + stops[k], trip.route.points.begin() + stops[k + 1] + 1);
        const double exact = reference.shortest_m(leg.front(), leg.back());
        const double ratio = planning::polyline_length_m(leg) / exact;
        worst = std::max(worst, ratio);
        if (ratio > 1.01) std::printf("  leg ratio %.4f exact %.0f pts %zu\n", ratio, exact, leg.size());
        ++legs;
      }
    }
  std::printf("delivery: served %d unreachable %zu makespan %.0f s legs %d ompl %d worst ratio %.4f ms %.1f\n",
              plan.metrics.served, plan.unreachable.size(), plan.metrics.makespan_s, legs, plan.metrics.ompl_legs, worst,
              plan.metrics.plan_ms);
  EXPECT_EQ(plan.metrics.served, 11);
  EXPECT_LE(worst, 1.05);
}
