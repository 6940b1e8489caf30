// Scan planner: coverage by rasterisation on convex, concave, holed and multi-vehicle areas; the
// minimum observation time everywhere; no leg in a no-fly zone; seeded repeats; degenerate input.
#include <gtest/gtest.h>

#include <sar/geo/error.hpp>
#include <sar/geo/geojson.hpp>
#include <sar/tools/plan_scenarios.hpp>

#include "../../planning/src/decomposition.hpp"

namespace bg = boost::geometry;
using namespace sar;

namespace {

planning::ScanPlan planned(const planning::ScanProblem& problem, const planning::ScanConfig& config = {}) {
  planning::ScanPlan plan = planning::plan_scan(problem, config);
  planning::evaluate_coverage(plan, problem, config);
  return plan;
}

geo::Polygon polygon(const std::vector<std::pair<double, double>>& en,
                     const std::vector<std::vector<std::pair<double, double>>>& holes = {}) {
  geo::RingNE outer;
  for (const auto& [e, n] : en) outer.emplace_back(n, e);
  std::vector<geo::RingNE> inner;
  for (const auto& h : holes) {
    inner.emplace_back();
    for (const auto& [e, n] : h) inner.back().emplace_back(n, e);
  }
  return geo::make_polygon(outer, inner);
}

planning::ScanProblem single_vehicle(const geo::Polygon& area) {
  planning::ScanProblem p = tools::paper_scan_problem();
  p.area = {area};
  p.vehicles.resize(1);
  return p;
}

int segments_in_no_fly(const planning::ScanPlan& plan, const geo::MultiPolygon& no_fly) {
  int bad = 0;
  for (const auto& v : plan.vehicles)
    for (std::size_t i = 0; i + 1 < v.route.points.size(); ++i) {
      const bg::model::linestring<geo::PointEN> s{v.route.points[i], v.route.points[i + 1]};
      for (const auto& p : no_fly) bad += bg::relate(s, p, bg::de9im::mask("T********"));
    }
  return bad;
}

void expect_full_coverage(const planning::ScanPlan& plan, double min_observation_s = 5.0) {
  EXPECT_EQ(plan.metrics.coverage, 1.0);
  EXPECT_GE(plan.metrics.min_observation_s, min_observation_s);
}

}  // namespace

TEST(ScanPlanner, PaperAreaTwoVehiclesCoveredAndBalanced) {
  const auto problem = tools::paper_scan_problem();
  const auto plan = planned(problem);
  expect_full_coverage(plan);
  // Time-first sweep directions. The ratio counts what a sweep of the area's width would not need:
  // the outer lines moved towards the edges and the line ends run on for the lean (1.152 without
  // them, 1.277).
  EXPECT_LE(plan.metrics.sweep_ratio, 1.29);
  ASSERT_EQ(plan.vehicles.size(), 2u);
  const double t0 = plan.vehicles[0].flight_time_s, t1 = plan.vehicles[1].flight_time_s;
  EXPECT_LE(std::max(t0, t1) / std::min(t0, t1), 1.05);
  for (std::size_t v = 0; v < 2; ++v) {
    const auto& route = plan.vehicles[v].route;
    const Eigen::Vector3d home = problem.frame.to_ned(problem.vehicles[v].home);
    EXPECT_NEAR(route.points.front().x(), home.y(), 1e-6);
    EXPECT_NEAR(route.points.back().y(), home.x(), 1e-6);
    EXPECT_LT(plan.vehicles[v].scan_start, plan.vehicles[v].scan_end);
  }
  // The footprint of the PAL camera at 50 m, 46.6 m across and 35.0 m along, less the border where
  // the detector credits no time in view (3.26 m a side).
  const auto& s = plan.vehicles[0].sweep;
  const double inset_m = db::FrameInset::inset_m();
  EXPECT_NEAR(s.usable_width_m, 2 * 50 * std::tan(25 * M_PI / 180) - 2 * inset_m, 1.5);
  EXPECT_NEAR(s.along_max_m - s.along_min_m, 2 * 50 * std::tan(25 * M_PI / 180) * 0.75 - 2 * inset_m, 1.0);
  // The lean of a 10 m/s wind (8 deg) moves a nadir view 50 m x tan(8 deg) either way.
  EXPECT_NEAR(s.edge_margin_across_m, 50 * std::tan(8 * M_PI / 180), 0.05);
  EXPECT_NEAR(s.edge_margin_along_m, 50 * std::tan(8 * M_PI / 180), 0.05);
  // Lines end on the edge, so the speed lets the edge stay in view for the observation time.
  EXPECT_NEAR(s.scan_speed_mps, s.along_max_m / (5.0 * 1.2), 1e-9);
}

TEST(ScanPlanner, ShortestSweepsMeetTheSweepRatio) {
  planning::ScanConfig config;
  config.shortest_sweeps = true;
  const auto plan = planned(tools::paper_scan_problem(), config);
  expect_full_coverage(plan);
  EXPECT_LE(plan.metrics.sweep_ratio, 1.29);
}

// An oblique camera leaned back by the margin looks to the horizon: refused naming the key, never
// planned with lines run on for the view's whole range.
TEST(ScanPlanner, ALeanThatTurnsTheViewToTheHorizonIsRefused) {
  auto problem = single_vehicle(polygon({{0, 0}, {160, 0}, {160, 90}, {0, 90}}));
  problem.ptu = {0.0, -25 * M_PI / 180};
  planning::ScanConfig config;
  EXPECT_GT(planned(problem, config).vehicles[0].sweep.edge_margin_along_m, 50 * std::tan(8 * M_PI / 180));
  config.lean_margin_deg = 30;
  try {
    (void)planned(problem, config);
    ADD_FAILURE() << "planned";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("leaned 30 deg (scan.lean_margin_deg)"), std::string::npos)
        << e.what();
  }
}

// The airframe leans into the wind and its camera's footprint moves downwind, the same way on
// every line: the plan keeps the area covered for the whole observation time with every footprint
// moved by the lean margin (here: the area to cover moved the other way under the same routes).
TEST(ScanPlanner, CoverageHoldsWithTheFootprintMovedByTheLean) {
  auto moved_coverage = [](planning::ScanConfig config) {
    const geo::Polygon area = polygon({{0, 0}, {160, 0}, {160, 90}, {0, 90}});
    const auto problem = single_vehicle(area);
    planning::ScanPlan plan = planned(problem, config);
    const geo::MultiPolygon free_area = plan.free_area;
    const double shift_m = 50 * std::tan(8 * M_PI / 180);  // nadir at 50 m
    double worst = 1.0, least_s = 1e9;
    for (const auto& [de, dn] :
         std::vector<std::pair<double, double>>{{shift_m, 0}, {-shift_m, 0}, {0, shift_m}, {0, -shift_m}}) {
      plan.free_area = free_area;
      for (auto& polygon : plan.free_area)
        for (auto& p : polygon.outer()) p = {p.x() + de, p.y() + dn};
      planning::evaluate_coverage(plan, problem, config);
      worst = std::min(worst, plan.metrics.coverage);
      least_s = std::min(least_s, plan.metrics.min_observation_s);
    }
    return std::make_pair(worst, least_s);
  };
  const auto [covered, least_s] = moved_coverage({});
  EXPECT_EQ(covered, 1.0);
  EXPECT_GE(least_s, 5.0);
  planning::ScanConfig level;
  level.lean_margin_deg = 0;
  const auto [covered_level, least_level_s] = moved_coverage(level);
  EXPECT_TRUE(covered_level < 0.99 || least_level_s < 4.5)
      << "without the margin the moved footprint leaves an edge unseen or seen too briefly: " << covered_level
      << ", " << least_level_s << " s";
}

// Five helicopters for an area one covers in two lines: each got one line a few metres from the
// next, all at one height at once. Only as many fly as one vehicle's lines, the nearest ones, on
// lines a line spacing apart; the others stay on the ground, and the area is still covered.
TEST(ScanPlanner, SpareVehiclesStayOnTheGroundRatherThanFlySideBySide) {
  planning::ScanProblem p = single_vehicle(polygon({{0, 0}, {30, 0}, {30, 33}, {0, 33}}));
  const planning::ScanPlan one = planned(p);
  ASSERT_EQ(one.vehicles.size(), 1u);
  const int lines = one.vehicles[0].lines;
  ASSERT_GE(lines, 1);
  ASSERT_LT(lines, 5);
  planning::VehicleSpec base = p.vehicles[0];
  p.vehicles.clear();
  for (int i = 0; i < 5; ++i) {
    planning::VehicleSpec v = base;
    v.id = "uav" + std::to_string(i + 1);
    v.home = p.frame.to_geodetic({-20.0 - 100.0 * i, 15.0, 0.0});  // uav1 nearest
    p.vehicles.push_back(v);
  }
  const planning::ScanPlan five = planned(p);
  ASSERT_EQ(five.vehicles.size(), 5u);
  int flying = 0;
  for (std::size_t i = 0; i < five.vehicles.size(); ++i) {
    const bool flies = !five.vehicles[i].route.segments.empty();
    flying += flies;
    if (i >= static_cast<std::size_t>(lines)) {
      EXPECT_FALSE(flies) << five.vehicles[i].vehicle_id;
    }
    if (!flies) {
      EXPECT_EQ(five.vehicles[i].lines, 0);
    }
  }
  EXPECT_GE(flying, 1);
  EXPECT_LE(flying, lines);
  expect_full_coverage(five);
}

// A vehicle 3 km away would fly 6 km to help scan a field one near vehicle covers in minutes:
// the search ends sooner without it, so it stays on the ground; two near ones share the area.
TEST(ScanPlanner, AFarVehicleThatWouldEndTheSearchLaterStaysOnTheGround) {
  planning::ScanProblem p = single_vehicle(polygon({{0, 0}, {150, 0}, {150, 120}, {0, 120}}));
  planning::VehicleSpec near = p.vehicles[0], far = near;
  near.home = p.frame.to_geodetic({-20.0, 60.0, 0.0});
  far.id = "far";
  far.home = p.frame.to_geodetic({-3000.0, 60.0, 0.0});
  p.vehicles = {near, far};
  const planning::ScanPlan alone = planned(p);
  ASSERT_EQ(alone.vehicles.size(), 2u);
  EXPECT_FALSE(alone.vehicles[0].route.segments.empty());
  EXPECT_TRUE(alone.vehicles[1].route.segments.empty()) << alone.vehicles[1].flight_time_s << " s";
  EXPECT_GE(alone.vehicles[0].lines, 4);
  expect_full_coverage(alone);
  // Brought near, it helps: both fly, and the search ends sooner than with one.
  p.vehicles[1].home = p.frame.to_geodetic({-20.0, 90.0, 0.0});
  const planning::ScanPlan shared = planned(p);
  EXPECT_FALSE(shared.vehicles[0].route.segments.empty());
  EXPECT_FALSE(shared.vehicles[1].route.segments.empty());
  EXPECT_LT(shared.metrics.max_flight_time_s, 0.8 * alone.metrics.max_flight_time_s);
  expect_full_coverage(shared);
}

TEST(ScanPlanner, ConvexRotatedArea) {
  const auto plan = planned(single_vehicle(polygon({{0, 0}, {200, 120}, {140, 260}, {-60, 140}})));
  expect_full_coverage(plan);
  EXPECT_LE(plan.metrics.sweep_ratio, 1.35);
}

TEST(ScanPlanner, ConcaveArea) {
  const auto plan =
      planned(single_vehicle(polygon({{0, 0}, {300, 0}, {300, 80}, {90, 80}, {90, 250}, {0, 250}})));
  expect_full_coverage(plan);
  EXPECT_GE(plan.vehicles[0].cells, 1);
}

TEST(ScanPlanner, AreaWithHoles) {
  const auto plan = planned(single_vehicle(
      polygon({{0, 0}, {400, 0}, {400, 300}, {0, 300}},
              {{{60, 60}, {140, 60}, {140, 120}, {60, 120}}, {{250, 150}, {330, 150}, {290, 240}}})));
  expect_full_coverage(plan);
  EXPECT_GE(plan.vehicles[0].cells, 3);  // the holes split the area
}

TEST(ScanPlanner, ConcaveHolesNoFlyThreeVehicles) {
  const auto problem = tools::complex_scan_problem();
  const auto plan = planned(problem);
  expect_full_coverage(plan);
  EXPECT_EQ(segments_in_no_fly(plan, problem.no_fly), 0);
  double lo = 1e300, hi = 0;
  for (const auto& v : plan.vehicles) {
    lo = std::min(lo, v.flight_time_s);
    hi = std::max(hi, v.flight_time_s);
  }
  EXPECT_LE(hi / lo, 1.15) << "scan time split among vehicles";
  // A no-fly zone lies between uav2's home and the area: its transit goes around.
  EXPECT_GT(plan.vehicles[1].route.length_m(planning::SegmentKind::Transit), 0.0);
}

TEST(ScanPlanner, LongerObservationTimeAndForwardLookingCamera) {
  planning::ScanProblem problem = tools::paper_scan_problem();
  problem.ptu = {0.0, geo::deg_to_rad(-60.0)};  // looking ahead: lines must start before the edge
  planning::ScanConfig config;
  config.min_observation_s = 8.0;
  const auto plan = planned(problem, config);
  expect_full_coverage(plan, 8.0);
  EXPECT_GT(plan.vehicles[0].sweep.extend_start_m, 0.0);
}

TEST(ScanPlanner, SeededPlansRepeatExactly) {
  const auto problem = tools::complex_scan_problem();
  const auto a = planning::plan_scan(problem), b = planning::plan_scan(problem);
  ASSERT_EQ(a.vehicles.size(), b.vehicles.size());
  for (std::size_t v = 0; v < a.vehicles.size(); ++v) {
    ASSERT_EQ(a.vehicles[v].route.points.size(), b.vehicles[v].route.points.size());
    for (std::size_t i = 0; i < a.vehicles[v].route.points.size(); ++i) {
      EXPECT_EQ(a.vehicles[v].route.points[i].x(), b.vehicles[v].route.points[i].x());
      EXPECT_EQ(a.vehicles[v].route.points[i].y(), b.vehicles[v].route.points[i].y());
    }
  }
}

TEST(ScanPlanner, AreaEntirelyInsideNoFlyIsAnError) {
  planning::ScanProblem problem = tools::paper_scan_problem();
  problem.no_fly = {polygon({{-10, -10}, {300, -10}, {300, 200}, {-10, 200}})};
  try {
    (void)planning::plan_scan(problem);
    FAIL() << "expected an error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("nothing left to search"), std::string::npos) << e.what();
  }
}

TEST(ScanPlanner, HomeInsideNoFlyIsAnError) {
  planning::ScanProblem problem = tools::paper_scan_problem();
  problem.no_fly = {polygon({{20, -50}, {60, -50}, {60, -10}, {20, -10}})};  // around uav1's home
  try {
    (void)planning::plan_scan(problem);
    FAIL() << "expected an error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("uav1: home lies inside a no-fly zone"), std::string::npos)
        << e.what();
  }
}

TEST(ScanPlanner, CameraAboveTheHorizonIsAnError) {
  planning::ScanProblem problem = tools::paper_scan_problem();
  problem.ptu = {0.0, 0.0};  // looking at the horizon
  EXPECT_THROW((void)planning::plan_scan(problem), InputError);
}

TEST(ScanPlanner, DegenerateAreaFilesAreRejectedWithTheFeature) {
  const geo::LocalFrame frame({55.7, 13.4, 0.0});
  const std::string zero_area =
      R"({"type":"Polygon","coordinates":[[[13.4,55.7],[13.401,55.7],[13.402,55.7],[13.4,55.7]]]})";
  const std::string bow_tie =
      R"({"type":"FeatureCollection","features":[{"type":"Feature","properties":{},"geometry":{"type":"Polygon",)"
      R"("coordinates":[[[13.4,55.7],[13.401,55.701],[13.401,55.7],[13.4,55.701],[13.4,55.7]]]}}]})";
  for (const std::string& text : {zero_area, bow_tie}) {
    try {
      (void)geo::parse_polygon_features(text, "area.geojson", frame);
      FAIL() << "expected an error for " << text;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("area.geojson: feature 0"), std::string::npos) << e.what();
    }
  }
}

TEST(Decomposition, CellsAreMonotoneAndTileTheRegion) {
  const auto problem = tools::complex_scan_problem();
  geo::MultiPolygon free_area;
  bg::difference(problem.area, problem.no_fly, free_area);
  for (double angle : {0.0, 0.3, M_PI / 2}) {
    const auto rotated = planning::detail::rotate(free_area, angle);
    const auto cells = planning::detail::boustrophedon_cells(rotated);
    double sum = 0.0;
    for (const auto& c : cells) {
      EXPECT_TRUE(planning::detail::is_horizontally_monotone(c)) << bg::wkt(c);
      sum += bg::area(c);
    }
    EXPECT_NEAR(sum, bg::area(free_area), 1e-3 * bg::area(free_area));
  }
}
