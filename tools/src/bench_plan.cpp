// `sar bench plan`: the planners on the paper's area, a concave area with holes and no-fly zones,
// and an 11-body delivery among 20 no-fly polygons; planning time as Google Benchmark medians,
// quality against exact references (rasterised coverage, visibility-graph shortest paths).
#include "median_collector.hpp"

#include <sar/tools/commands.hpp>
#include <sar/tools/plan_scenarios.hpp>

#include <cstdio>
#include <iostream>
#include <memory>

namespace bg = boost::geometry;

namespace sar::tools {
namespace {

struct BenchPlanOptions {
  bool json = false;
  int repetitions = 5;
};

// Route segments that enter a no-fly polygon's interior (Boost.Geometry).
int legs_in_no_fly(const std::vector<const planning::Route*>& routes, const geo::MultiPolygon& no_fly) {
  int bad = 0;
  for (const auto* r : routes)
    for (std::size_t i = 0; i + 1 < r->points.size(); ++i) {
      const bg::model::linestring<geo::PointEN> s{r->points[i], r->points[i + 1]};
      for (const auto& p : no_fly)
        if (bg::relate(s, p, bg::de9im::mask("T********"))) {
          ++bad;
          break;
        }
    }
  return bad;
}

// Longest leg (stop to stop) over the exact shortest path between its ends.
double max_length_ratio(const planning::DeliveryPlan& plan, const VisibilityGraph& reference) {
  double worst = 0.0;
  for (const auto& v : plan.vehicles)
    for (const auto& trip : v.trips) {
      std::vector<std::size_t> stops = {0};
      stops.insert(stops.end(), trip.drop_points.begin(), trip.drop_points.end());
      stops.push_back(trip.route.points.size() - 1);
      for (std::size_t k = 0; k + 1 < stops.size(); ++k) {
        const std::vector<geo::PointEN> leg(
            trip.route.points.begin() + static_cast<std::ptrdiff_t>(stops[k]),
            trip.route.points.begin() + static_cast<std::ptrdiff_t>(stops[k + 1] + 1));
        worst =
            std::max(worst, planning::polyline_length_m(leg) / reference.shortest_m(leg.front(), leg.back()));
      }
    }
  return worst;
}

nlohmann::json scan_figures(const planning::ScanProblem& problem, const planning::ScanConfig& config,
                            double ms) {
  planning::ScanPlan plan = planning::plan_scan(problem, config);
  planning::evaluate_coverage(plan, problem, config);
  std::vector<const planning::Route*> routes;
  for (const auto& v : plan.vehicles) routes.push_back(&v.route);
  return {{"coverage", plan.metrics.coverage},
          {"min_observation_s", plan.metrics.min_observation_s},
          {"sweep_ratio", plan.metrics.sweep_ratio},
          {"route_length_m", plan.metrics.route_length_m},
          {"flight_time_s", plan.metrics.max_flight_time_s},
          {"legs_in_no_fly", legs_in_no_fly(routes, problem.no_fly)},
          {"vehicles", plan.vehicles.size()},
          {"ms", ms}};
}

int run(const BenchPlanOptions& o) {
  int argc = 1;
  char name[] = "sar-bench";
  char* argv[] = {name, nullptr};
  benchmark::Initialize(&argc, argv);
  const planning::ScanProblem paper = paper_scan_problem();
  const planning::ScanProblem complex = complex_scan_problem();
  const planning::DeliveryProblem delivery = delivery_problem();
  planning::ScanConfig shortest;
  shortest.shortest_sweeps = true;
  const std::vector<std::pair<std::string, planning::PathAlgorithm>> algorithms = {
      {"prm_star", planning::PathAlgorithm::PrmStar},
      {"rrt_star", planning::PathAlgorithm::RrtStar},
      {"bit_star", planning::PathAlgorithm::BitStar}};

  auto configure = [](benchmark::internal::Benchmark* b, int reps) {
    b->Repetitions(reps)->ReportAggregatesOnly(true)->UseRealTime()->MinTime(0.05)->Unit(
        benchmark::kMillisecond);
  };
  configure(benchmark::RegisterBenchmark("scan_paper",
                                         [&](benchmark::State& s) {
                                           for (auto _ : s)
                                             benchmark::DoNotOptimize(planning::plan_scan(paper));
                                         }),
            o.repetitions);
  configure(benchmark::RegisterBenchmark("scan_paper_shortest_sweeps",
                                         [&](benchmark::State& s) {
                                           for (auto _ : s)
                                             benchmark::DoNotOptimize(planning::plan_scan(paper, shortest));
                                         }),
            o.repetitions);
  configure(benchmark::RegisterBenchmark("scan_complex",
                                         [&](benchmark::State& s) {
                                           for (auto _ : s)
                                             benchmark::DoNotOptimize(planning::plan_scan(complex));
                                         }),
            o.repetitions);
  for (const auto& [label, algorithm] : algorithms) {
    planning::DeliveryConfig config;
    config.paths.algorithm = algorithm;
    // The anytime planners are slow per plan: fewer repetitions, one plan each.
    auto* b =
        benchmark::RegisterBenchmark(("delivery_" + label).c_str(), [&delivery, config](benchmark::State& s) {
          for (auto _ : s) benchmark::DoNotOptimize(planning::plan_delivery(delivery, config));
        });
    if (algorithm == planning::PathAlgorithm::PrmStar)
      configure(b, o.repetitions);
    else
      b->Repetitions(3)->ReportAggregatesOnly(true)->UseRealTime()->Iterations(1)->Unit(
          benchmark::kMillisecond);
  }
  MedianCollector collector;
  benchmark::RunSpecifiedBenchmarks(&collector);
  auto ms = [&](const std::string& n) { return 1e3 * collector.seconds[n]; };

  nlohmann::json out;
  out["scan_paper"] = scan_figures(paper, {}, ms("scan_paper"));
  out["scan_paper_shortest_sweeps"] = scan_figures(paper, shortest, ms("scan_paper_shortest_sweeps"));
  out["scan_complex"] = scan_figures(complex, {}, ms("scan_complex"));
  const VisibilityGraph reference(delivery.no_fly);
  nlohmann::json planners = nlohmann::json::object();
  for (const auto& [label, algorithm] : algorithms) {
    planning::DeliveryConfig config;
    config.paths.algorithm = algorithm;
    const planning::DeliveryPlan plan = planning::plan_delivery(delivery, config);
    std::vector<const planning::Route*> routes;
    for (const auto& v : plan.vehicles)
      for (const auto& t : v.trips) routes.push_back(&t.route);
    planners[label] = {{"max_length_ratio", max_length_ratio(plan, reference)},
                       {"ms", ms("delivery_" + label)},
                       {"served", plan.metrics.served},
                       {"makespan_s", plan.metrics.makespan_s},
                       {"legs_in_no_fly", legs_in_no_fly(routes, delivery.no_fly)},
                       {"ompl_legs", plan.metrics.ompl_legs}};
  }
  out["delivery"] = planners["prm_star"];
  out["delivery"]["planner"] = "prm_star";
  out["delivery"]["bodies"] = delivery.bodies.size();
  out["delivery"]["no_fly_polygons"] = delivery.no_fly.size();
  out["delivery_planners"] = planners;
  if (o.json) {
    std::cout << out.dump(2) << "\n";
    return 0;
  }
  for (const char* key : {"scan_paper", "scan_paper_shortest_sweeps", "scan_complex"}) {
    const auto& s = out[key];
    std::printf(
        "%-27s coverage %.4f  least observation %.2f s  sweep ratio %.3f  flight %.0f s  legs in no-fly %d  "
        "%.1f ms\n",
        key, s["coverage"].get<double>(), s["min_observation_s"].get<double>(),
        s["sweep_ratio"].get<double>(), s["flight_time_s"].get<double>(), s["legs_in_no_fly"].get<int>(),
        s["ms"].get<double>());
  }
  for (const auto& [label, p] : planners.items())
    std::printf(
        "delivery %-18s max leg / shortest %.4f  served %d  makespan %.0f s  legs in no-fly %d  %.1f ms\n",
        label.c_str(), p["max_length_ratio"].get<double>(), p["served"].get<int>(),
        p["makespan_s"].get<double>(), p["legs_in_no_fly"].get<int>(), p["ms"].get<double>());
  return 0;
}

}  // namespace

void add_bench_plan_command(CLI::App& bench, Action& action) {
  auto o = std::make_shared<BenchPlanOptions>();
  CLI::App* cmd = bench.add_subcommand("plan", "Scan and delivery planners: time, coverage, path quality");
  cmd->add_flag("--json", o->json, "print JSON only");
  cmd->add_option("--repetitions", o->repetitions, "repetitions per benchmark (median reported)")
      ->check(CLI::Range(2, 1000));  // one repetition has no median
  cmd->callback([&action, o] { action = [o] { return run(*o); }; });
}

}  // namespace sar::tools
