// `sar bench sim`: PAL thermal + colour frame pairs rendered per second from a world with bodies,
// distractors and ground cover, single-threaded and on two threads (one renderer each).
#include "median_collector.hpp"

#include <sar/geo/error.hpp>
#include <sar/sim/render.hpp>
#include <sar/tools/commands.hpp>

#include <opencv2/core/utility.hpp>

#include <malloc.h>
#include <atomic>
#include <cmath>
#include <iostream>
#include <memory>
#include <thread>

namespace sar::tools {
namespace {

struct BenchSimOptions {
  bool json = false;
  int repetitions = 5;
};

sim::World bench_world() {
  nlohmann::json bodies = nlohmann::json::array(), distractors = nlohmann::json::array();
  for (int i = 0; i < 11; ++i)
    bodies.push_back({{"lat", 55.6950 + 0.00015 * i},
                      {"lon", 13.4440 + 0.0003 * (i % 4)},
                      {"heading_deg", 33 * i},
                      {"kind", i % 3 ? "person" : "dummy"}});
  for (int i = 0; i < 6; ++i)
    distractors.push_back(
        {{"lat", 55.6952 + 0.0002 * i}, {"lon", 13.4452}, {"kind", i % 2 ? "car" : "animal"}});
  const nlohmann::json road = {{"class", "asphalt"},
                               {"polygon",
                                {{"type", "Polygon"},
                                 {"coordinates",
                                  {{{13.4435, 55.6955},
                                    {13.4480, 55.6955},
                                    {13.4480, 55.6956},
                                    {13.4435, 55.6956},
                                    {13.4435, 55.6955}}}}}}};
  return sim::parse_world({{"origin", {{"lat", 55.6950}, {"lon", 13.4440}, {"alt_m", 60.0}}},
                           {"ground_cover", {road}},
                           {"bodies", bodies},
                           {"distractors", distractors}},
                          "bench world");
}

int run(const BenchSimOptions& o) {
  cv::setNumThreads(1);
  // Frame-sized buffers come and go every frame: keep them on the heap instead of fresh mmaps,
  // whose page faults cost more than the rendering on this virtual machine.
  mallopt(M_MMAP_THRESHOLD, 256 << 20);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  int argc = 1;
  char name[] = "sar-bench";
  char* argv[] = {name, nullptr};
  benchmark::Initialize(&argc, argv);
  const auto video = sim::vtest_avi();
  if (!video) throw InputError("vtest.avi not found (Debian opencv-doc; run scripts/setup)");
  const auto crops = sim::pedestrian_crops(*video, 100, 30, 70);
  const sim::World world = bench_world();
  const sim::Orthomosaic ortho(world, crops);
  const geo::Camera pal(geo::CameraIntrinsics::from_hfov(768, 576, geo::deg_to_rad(50.0)));
  geo::CameraMounting colour_mount;
  colour_mount.camera_offset_ptu_m = {0.0, 0.2, 0.0};
  auto pose = [&](int i, const geo::CameraMounting& m) {  // flying east at 10 m/s, 25 Hz, 50 m up
    geo::VehiclePose v;
    v.position_ned_m = {40.0, 0.4 * (i % 250), -50.0};
    v.attitude.yaw_rad = M_PI / 2;
    return geo::camera_pose(v, {0.0, -M_PI / 2}, m);
  };
  auto render_pairs = [&](sim::Renderer& r, int first, int n) {
    for (int i = first; i < first + n; ++i) {
      benchmark::DoNotOptimize(r.thermal(pal, pose(i, {})));
      benchmark::DoNotOptimize(r.colour(pal, pose(i, colour_mount)));
    }
  };
  auto configure = [&o](benchmark::internal::Benchmark* b) {
    b->Repetitions(o.repetitions)->ReportAggregatesOnly(true)->UseRealTime()->MinTime(0.3);
  };
  sim::Renderer single(ortho, world, {}, 1);
  configure(benchmark::RegisterBenchmark("render_pair", [&](benchmark::State& s) {
    int i = 0;
    for (auto _ : s) render_pairs(single, i++, 1);
  }));
  // Two renderers, one per core, taking pairs from a shared counter: the two cores of this virtual
  // machine are not always equally fast (one thread pinned to each ran 311 and 200 pairs/s in the
  // same minute), and an even split would measure twice the slower one.
  constexpr int kPairsPerIteration = 40;
  sim::Renderer left(ortho, world, {}, 2), right(ortho, world, {}, 3);
  configure(benchmark::RegisterBenchmark("render_2_threads_x40_pairs", [&](benchmark::State& s) {
    int first = 0;
    for (auto _ : s) {
      std::atomic<int> next{0};
      auto take = [&](sim::Renderer& r) {
        for (int k; (k = next++) < kPairsPerIteration;) render_pairs(r, first + k, 1);
      };
      std::thread t([&] { take(left); });
      take(right);
      t.join();
      first += kPairsPerIteration;
    }
  }));
  MedianCollector collector;
  benchmark::RunSpecifiedBenchmarks(&collector);
  nlohmann::json j;
  j["render_pairs_per_s_1_thread"] = 1.0 / collector.seconds["render_pair"];
  j["render_pairs_per_s"] = kPairsPerIteration / collector.seconds["render_2_threads_x40_pairs"];
  j["threads"] = 2;
  j["frame"] = "PAL 768x576 thermal (8-bit AGC) + PAL colour, 5 cm orthomosaic";
  const double detector_scale = sim::RenderConfig{}.thermal_detector_scale;  // what missions render with
  j["thermal_detector_px"] = {static_cast<int>(std::lround(768 * detector_scale)),
                              static_cast<int>(std::lround(576 * detector_scale))};
  j["ortho_px"] = {ortho.colour().cols, ortho.colour().rows};
  if (o.json) {
    std::cout << j.dump(2) << "\n";
  } else {
    std::cout << "PAL pairs rendered per second: " << j["render_pairs_per_s"].get<double>()
              << " on 2 threads, " << j["render_pairs_per_s_1_thread"].get<double>() << " on 1\n";
  }
  return 0;
}

}  // namespace

void add_bench_sim_command(CLI::App& bench, Action& action) {
  auto o = std::make_shared<BenchSimOptions>();
  CLI::App* cmd = bench.add_subcommand("sim", "Simulator: PAL thermal + colour pairs rendered per second");
  cmd->add_flag("--json", o->json, "print JSON only");
  cmd->add_option("--repetitions", o->repetitions, "repetitions per benchmark (median reported)")
      ->check(CLI::Range(2, 1000));  // one repetition has no median
  cmd->callback([&action, o] { action = [o] { return run(*o); }; });
}

}  // namespace sar::tools
