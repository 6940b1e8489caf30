// Delivery planner: every leg collision-free and within 5 % of the exact shortest path, plans
// repeat for a seed, capacity and certainty order respected, unreachable bodies reported.
#include <gtest/gtest.h>

#include <sar/geo/error.hpp>
#include <sar/tools/plan_scenarios.hpp>

namespace bg = boost::geometry;
using namespace sar;

namespace {

// Legs stop to stop (base, drops, base) of every trip.
std::vector<std::vector<geo::PointEN>> legs_of(const planning::DeliveryPlan& plan) {
  std::vector<std::vector<geo::PointEN>> legs;
  for (const auto& v : plan.vehicles)
    for (const auto& trip : v.trips) {
      std::vector<std::size_t> stops = {0};
      stops.insert(stops.end(), trip.drop_points.begin(), trip.drop_points.end());
      stops.push_back(trip.route.points.size() - 1);
      for (std::size_t k = 0; k + 1 < stops.size(); ++k)
        legs.emplace_back(trip.route.points.begin() + static_cast<std::ptrdiff_t>(stops[k]),
                          trip.route.points.begin() + static_cast<std::ptrdiff_t>(stops[k + 1] + 1));
    }
  return legs;
}

geo::Polygon square(double e0, double n0, double e1, double n1) {
  return geo::make_polygon({{n0, e0}, {n1, e0}, {n1, e1}, {n0, e1}});
}

planning::DeliveryProblem small_problem() {
  planning::DeliveryProblem p;
  p.frame = geo::LocalFrame({55.7, 13.4, 0.0});
  p.base = {0, 0};
  planning::VehicleSpec v;
  v.id = "uav1";
  p.vehicles = {v};
  return p;
}

std::string reason_of(const planning::DeliveryPlan& plan, std::size_t body) {
  for (const auto& u : plan.unreachable)
    if (u.body == body) return u.reason;
  return "";
}

}  // namespace

TEST(DeliveryPlanner, LegsNearShortestAndCollisionFreeOverSeeds) {
  // The bench's scenario and four more layouts: every leg of every plan within 5 %.
  for (unsigned seed : {7u, 1u, 2u, 3u, 4u}) {
    const auto problem = tools::delivery_problem(seed);
    ASSERT_EQ(problem.bodies.size(), 11u);
    ASSERT_EQ(problem.no_fly.size(), 20u);
    const auto plan = planning::plan_delivery(problem);
    EXPECT_EQ(plan.metrics.served, 11) << "seed " << seed;
    EXPECT_TRUE(plan.unreachable.empty());
    EXPECT_GT(plan.metrics.ompl_legs, 0);
    const tools::VisibilityGraph reference(problem.no_fly);
    for (const auto& leg : legs_of(plan)) {
      const double exact = reference.shortest_m(leg.front(), leg.back());
      EXPECT_LE(planning::polyline_length_m(leg), 1.05 * exact) << "seed " << seed;
      EXPECT_GE(planning::polyline_length_m(leg), exact - 1e-6);
      for (std::size_t i = 0; i + 1 < leg.size(); ++i)
        for (const auto& nf : problem.no_fly)
          EXPECT_FALSE(bg::relate(bg::model::linestring<geo::PointEN>{leg[i], leg[i + 1]}, nf,
                                  bg::de9im::mask("T********")));
    }
    for (const auto& v : plan.vehicles)
      for (const auto& t : v.trips) EXPECT_LE(static_cast<int>(t.bodies.size()), 3);
  }
}

TEST(DeliveryPlanner, SeededPlansRepeatExactly) {
  const auto problem = tools::delivery_problem();
  const auto a = planning::plan_delivery(problem), b = planning::plan_delivery(problem);
  ASSERT_EQ(a.vehicles.size(), b.vehicles.size());
  for (std::size_t v = 0; v < a.vehicles.size(); ++v) {
    ASSERT_EQ(a.vehicles[v].trips.size(), b.vehicles[v].trips.size());
    for (std::size_t t = 0; t < a.vehicles[v].trips.size(); ++t) {
      const auto& pa = a.vehicles[v].trips[t].route.points;
      const auto& pb = b.vehicles[v].trips[t].route.points;
      ASSERT_EQ(pa.size(), pb.size());
      for (std::size_t i = 0; i < pa.size(); ++i) {
        EXPECT_EQ(pa[i].x(), pb[i].x());
        EXPECT_EQ(pa[i].y(), pb[i].y());
      }
    }
  }
}

TEST(DeliveryPlanner, HigherCertaintyFirstAmongEquals) {
  auto p = small_problem();
  p.vehicles[0].packages_per_trip = 1;
  p.bodies = {{"unsure", {200, 0}, 0.6}, {"sure", {-200, 0}, 0.95}};  // equally far
  const auto plan = planning::plan_delivery(p);
  ASSERT_EQ(plan.vehicles[0].trips.size(), 2u);
  EXPECT_EQ(p.bodies[plan.vehicles[0].trips[0].bodies[0]].id, "sure");
  EXPECT_GT(plan.vehicles[0].trips[1].start_s, plan.vehicles[0].trips[0].end_s);  // reload between trips
}

TEST(DeliveryPlanner, TwoVehiclesShareTheWork) {
  auto p = small_problem();
  planning::VehicleSpec second = p.vehicles[0];
  second.id = "uav2";
  p.vehicles.push_back(second);
  p.vehicles[0].packages_per_trip = p.vehicles[1].packages_per_trip = 1;
  p.bodies = {{"a", {300, 0}, 0.9}, {"b", {-300, 0}, 0.9}};
  const auto plan = planning::plan_delivery(p);
  EXPECT_EQ(plan.vehicles[0].trips.size(), 1u);
  EXPECT_EQ(plan.vehicles[1].trips.size(), 1u);
}

TEST(DeliveryPlanner, UnreachableBodiesAreReportedWithTheReason) {
  auto p = small_problem();
  // A ring of no-fly around (500, 500) and a zone over (-300, 0).
  p.no_fly = {geo::make_polygon({{450, 450}, {550, 450}, {550, 550}, {450, 550}},
                                {{{480, 480}, {520, 480}, {520, 520}, {480, 520}}}),
              square(-320, -20, -280, 20)};
  p.bodies = {{"enclosed", {500, 500}, 0.9},
              {"under_zone", {-300, 0}, 0.9},
              {"far", {30000, 0}, 0.9},
              {"fine", {100, 100}, 0.9}};
  p.vehicles[0].endurance_s = 1200;
  const auto plan = planning::plan_delivery(p);
  EXPECT_EQ(plan.metrics.served, 1);
  ASSERT_EQ(plan.unreachable.size(), 3u);
  EXPECT_NE(reason_of(plan, 0).find("no path"), std::string::npos) << reason_of(plan, 0);
  EXPECT_NE(reason_of(plan, 1).find("inside a no-fly zone"), std::string::npos) << reason_of(plan, 1);
  EXPECT_NE(reason_of(plan, 2).find("endurance"), std::string::npos) << reason_of(plan, 2);
}

TEST(DeliveryPlanner, BaseInsideNoFlyIsAnError) {
  auto p = small_problem();
  p.no_fly = {square(-10, -10, 10, 10)};
  p.bodies = {{"a", {100, 0}, 0.9}};
  EXPECT_THROW((void)planning::plan_delivery(p), InputError);
}

// A map of hundreds of "bodies" is a map of false alarms: refused at once, saying the limit, not
// planned for minutes (1000 took more than two).
TEST(DeliveryPlanner, MoreBodiesThanAPlanServesAreRefusedAtOnce) {
  auto p = small_problem();
  for (int i = 0; i < 251; ++i)
    p.bodies.push_back({"b" + std::to_string(i), {10.0 + i % 16 * 10, 10.0 + i / 16 * 10}, 0.9});
  try {
    (void)planning::plan_delivery(p);
    ADD_FAILURE() << "251 bodies planned";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("251 to serve; a plan serves at most 250"), std::string::npos)
        << e.what();
  }
}
