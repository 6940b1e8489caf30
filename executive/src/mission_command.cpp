// `sar mission run MISSION --out DIR` (the whole search: executive/src/mission_run.hpp's stages)
// and `sar mission seeds` (the same mission over several platform seeds, and the table).
#include "mission.hpp"
#include "fleet_run.hpp"
#include "mission_run.hpp"

#include <sar/executive/commands.hpp>
#include <sar/geo/error.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>

namespace sar::executive {
namespace {

namespace fs = std::filesystem;

struct SeedsOptions {
  std::string mission, out;
  long first = 1, count = 10;
  bool json = false;
  Evaluator evaluator;
};

// The same mission over several seeds of its platform (new noise, new GPS bias per flight, new
// gusts): one output directory per seed and the table the rescue team would ask for first,
// "does it find everyone every time?".
int run_seeds(const SeedsOptions& o) {
  const fs::path out = fs::absolute(o.out);
  if (fs::exists(out) && !(fs::is_directory(out) && fs::is_empty(out)))
    throw InputError(out.string() + ": exists and is not an empty directory (outputs of an earlier run?)");
  if (o.first + o.count - 1 > 4294967295L)
    throw InputError("--first " + std::to_string(o.first) + " --count " + std::to_string(o.count) +
                     ": the last seed would be " + std::to_string(o.first + o.count - 1) +
                     ", beyond 4294967295");
  const Mission mission = read_mission(o.mission);
  nlohmann::json rows = nlohmann::json::array();
  if (!o.json)
    std::printf("%5s %7s %4s %7s %14s %7s %7s %7s %7s %7s\n", "seed", "found", "FP", "missed", "confirmed >5 m", "mean m",
                "p95 m", "bias m", "spread", "wall s");
  int every = 0, found = 0, truth = 0, fps = 0;
  for (long k = o.first; k < o.first + o.count; ++k) {
    RunOptions r;
    r.out = (out / ("seed-" + std::to_string(k))).string();
    r.quiet = true;
    r.seed = k;
    r.command = "mission seeds";
    r.evaluate_truth = o.evaluator;
    if (run_mission(mission, r) != 0) throw RuntimeFault("seed " + std::to_string(k) + ": mission failed");
    std::ifstream in(fs::path(r.out) / "report.json");
    const nlohmann::json rep = nlohmann::json::parse(in);
    if (!rep.contains("true_positives"))
      throw InputError(o.mission + ": the platform knows no truth, so there is nothing to tabulate");
    const auto& g = rep["geolocation"];
    auto num = [](const nlohmann::json& v) { return v.is_null() ? NAN : v.get<double>(); };
    nlohmann::json row = {{"seed", k},
                          {"bodies_truth", rep["bodies_truth"]},
                          {"true_positives", rep["true_positives"]},
                          {"false_positives", rep["false_positives"]},
                          {"missed", rep["missed"]},
                          {"missed_confirmed_nearby", rep.value("missed_confirmed_nearby", 0)},
                          {"mean_m", g["mean_m"]},
                          {"p95_m", g["p95_m"]},
                          {"bias_m", g.value("bias_m", nlohmann::json())},
                          {"spread_m", g["spread_m"]},
                          {"wall_s", rep["wall_s"]},
                          {"out", r.out}};
    rows.push_back(row);
    const int tp = rep["true_positives"].get<int>(), n = rep["bodies_truth"].get<int>();
    every += tp == n;
    found += tp;
    truth += n;
    fps += rep["false_positives"].get<int>();
    if (!o.json)
      std::printf("%5ld %4d/%-2d %4d %7d %14d %7.2f %7.2f %7.2f %7.2f %7.1f\n", k, tp, n,
                  rep["false_positives"].get<int>(), rep["missed"].get<int>(), row["missed_confirmed_nearby"].get<int>(),
                  num(g["mean_m"]), num(g["p95_m"]), num(row["bias_m"]), num(g["spread_m"]), rep["wall_s"].get<double>());
    std::fflush(stdout);
  }
  const nlohmann::json summary = {{"runs", o.count},
                                  {"runs_every_body_found", every},
                                  {"bodies_found", found},
                                  {"bodies_truth", truth},
                                  {"false_positives_per_run", static_cast<double>(fps) / static_cast<double>(o.count)},
                                  {"seeds", rows}};
  std::ofstream(out / "seeds.json") << summary.dump(2) << "\n";
  if (o.json) {
    std::cout << summary.dump(2) << "\n";
  } else {
    std::printf("every body found in %d of %ld runs; %d of %d bodies; %.2f false positives per run\n", every, o.count, found,
                truth, summary["false_positives_per_run"].get<double>());
  }
  return 0;
}

}  // namespace

void add_mission_commands(CLI::App& app, Action& action, Evaluator evaluator) {
  CLI::App* mission = app.add_subcommand("mission", "Fly a whole search mission");
  mission->require_subcommand(1);
  auto file = std::make_shared<std::string>();
  auto o = std::make_shared<RunOptions>();
  o->evaluate_truth = evaluator;
  CLI::App* run_cmd = mission->add_subcommand("run", "Run a mission file (docs/mission-format.md)");
  run_cmd->add_option("MISSION", *file, "mission file (JSON)")->required();
  run_cmd->add_option("--out", o->out, "output directory (new or empty)")->required();
  run_cmd->add_flag("--realtime", o->realtime, "pace the mission clock to real time");
  run_cmd->add_flag("--quiet", o->quiet, "no progress or summary");
  add_output_options(run_cmd, *o);
  run_cmd->add_flag("--json", o->json, "print report.json at the end");
  run_cmd->add_option("--seed", o->seed, "the platform's seed (overrides platform.config.seed)")
      ->check(CLI::Range(0L, 4294967295L));
  run_cmd->add_option("--record", o->record,
                      "also write every vehicle's flight into this folder (new or empty), in the project's format "
                      "(docs/flight-format.md): replay it with the replay platform or sar detect");
  run_cmd->add_flag("--beside-paper", o->beside_paper, "print the figures beside the paper's flight test");
  auto processes = std::make_shared<bool>(false);
  auto fo = std::make_shared<FleetOptions>();
  run_cmd->add_flag("--processes", *processes,
                    "fly each vehicle in a process of its own and run the ground station here, over Cyclone DDS on "
                    "loopback (docs/fleet.md)");
  run_cmd->add_flag("--insecure", fo->insecure, "with --processes: without DDS Security (no test keys made)");
  run_cmd->callback([&action, file, o, processes, fo] {
    action = [file, o, processes, fo] {
      return *processes ? run_processes(read_mission(*file), *o, *fo) : run_mission(read_mission(*file), *o);
    };
  });
  auto so = std::make_shared<SeedsOptions>();
  so->evaluator = evaluator;
  CLI::App* seeds_cmd = mission->add_subcommand("seeds", "Run a mission over several platform seeds and tabulate the results");
  seeds_cmd->add_option("MISSION", so->mission, "mission file (JSON)")->required();
  seeds_cmd->add_option("--out", so->out, "output directory (new or empty): seed-K/ per run and seeds.json")->required();
  seeds_cmd->add_option("--first", so->first, "first seed")->check(CLI::Range(0L, 4294967295L));
  seeds_cmd->add_option("--count", so->count, "number of seeds")->check(CLI::Range(1L, 1000L));
  seeds_cmd->add_flag("--json", so->json, "print seeds.json at the end");
  seeds_cmd->callback([&action, so] { action = [so] { return run_seeds(*so); }; });
}

void add_fleet_commands(CLI::App& app, Action& action, Evaluator evaluator) {
  auto file = std::make_shared<std::string>();
  auto o = std::make_shared<RunOptions>();
  auto f = std::make_shared<FleetOptions>();
  CLI::App* vehicle = app.add_subcommand("vehicle", "One helicopter of a fleet (docs/fleet.md)");
  vehicle->require_subcommand(1);
  CLI::App* vrun = vehicle->add_subcommand("run", "Fly one vehicle of a mission and publish its map over DDS");
  vrun->add_option("MISSION", *file, "mission file (JSON)")->required();
  vrun->add_option("--vehicle", f->vehicle, "the mission vehicle's id")->required();
  vrun->add_option("--out", o->out, "output directory (new or empty): the onboard map and log")->required();
  vrun->add_flag("--realtime", o->realtime, "pace the mission clock to real time");
  vrun->add_flag("--quiet", o->quiet, "no progress");
  vrun->add_option("--seed", o->seed, "the platform's seed (overrides platform.config.seed)")->check(CLI::Range(0L, 4294967295L));
  vrun->add_option("--linger", f->linger_s, "after landing, seconds to wait for the ground station to finish")
      ->capture_default_str()
      ->check(finite_number() & CLI::Range(0.0, 86400.0));
  vrun->add_flag("--resume", f->resume,
                 "restarted after a crash: go on with the onboard map in --out and publish it whole again");
  add_fleet_options(vrun, *f);
  vrun->callback([&action, file, o, f, vrun] {
    if (vrun->count("--partition") && f->partition.empty()) throw CLI::ValidationError("--partition", "must not be empty");
    action = [file, o, f] {
      o->command = "vehicle run";
      return run_vehicle(read_mission(*file), *o, *f);
    };
  });

  auto go = std::make_shared<RunOptions>();
  go->evaluate_truth = evaluator;
  auto gf = std::make_shared<FleetOptions>();
  auto gfile = std::make_shared<std::string>();
  CLI::App* ground = app.add_subcommand("ground", "The ground station of a fleet (docs/fleet.md)");
  ground->require_subcommand(1);
  CLI::App* grun = ground->add_subcommand("run", "Keep the fleet's merged map live and write the mission's outputs");
  grun->add_option("MISSION", *gfile, "mission file (JSON)")->required();
  grun->add_option("--out", go->out, "output directory (new or empty)")->required();
  grun->add_flag("--quiet", go->quiet, "no progress or summary");
  grun->add_flag("--json", go->json, "print report.json at the end");
  grun->add_option("--seed", go->seed, "the platform's seed, as the vehicles were given it (the truth to evaluate)")
      ->check(CLI::Range(0L, 4294967295L));
  grun->add_option("--silence", gf->silence_s, "seconds without a sample after which the vehicles not landed are lost")
      ->capture_default_str()
      ->check(finite_number() & CLI::Range(1.0, 86400.0));
  add_fleet_options(grun, *gf);
  grun->callback([&action, gfile, go, gf, grun] {
    if (grun->count("--partition") && gf->partition.empty()) throw CLI::ValidationError("--partition", "must not be empty");
    action = [gfile, go, gf] {
      go->command = "ground run";
      OutputFolder folder(go->out);
      return run_ground(read_mission(*gfile), *go, *gf, folder);
    };
  });
}

}  // namespace sar::executive
