// `sar bench db`: the per-frame cost of the saliency map (footprint query, t_frame updates, five
// observations, commit) with 10^3 .. 10^6 stored locations at the same density over a growing
// area, so a spatial index keeps the cost flat and a scan would not. The footprint moves as a
// helicopter flies (the headline figures) and, as a worst case, jumps anywhere every frame.
#include <sar/db/database.hpp>
#include <sar/detection/saliency.hpp>
#include <sar/tools/commands.hpp>

#include <benchmark/benchmark.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iomanip>
#include <iostream>
#include <memory>
#include <random>

namespace sar::tools {
namespace {

constexpr double kArea_m2_per_location = 400.0;  // one location per 20 m x 20 m
constexpr double kFootprintN_m = 35.0, kFootprintE_m = 46.0;  // PAL 50 deg at 50 m

struct BenchDbOptions {
  bool json = false;
  int frames = 2000;
  int max_exponent = 6;
  int page_size_bytes = db::OpenOptions{}.page_size_bytes;
  int cache_mib = db::OpenOptions{}.cache_mib;
  std::string dir;
};

struct Result {
  double median_us = 0, p99_us = 0;
  double misses_per_frame = 0, writes_per_frame = 0;  // SQLite page cache: pages read, pages written
};

// How the footprint moves from frame to frame.
enum class Motion {
  sweep,   ///< as the helicopter flies: 10 m/s at 25 Hz along straight lines across the area
  random,  ///< anywhere in the area each frame: no locality at all (worst case for caches)
};

Result measure(std::int64_t n, const BenchDbOptions& o, Motion motion) {
  const auto dir = o.dir.empty() ? std::filesystem::temp_directory_path() : std::filesystem::path(o.dir);
  const auto file = dir / ("sar-bench-db-" + std::to_string(n) + ".sqlite");
  for (const char* suffix : {"", "-wal", "-shm"}) std::filesystem::remove(file.string() + suffix);
  db::OpenOptions options;
  options.page_size_bytes = o.page_size_bytes;
  options.cache_mib = o.cache_mib;
  db::Database map = db::Database::open(file, {55.7, 13.4, 60.0}, options);
  const double side_m = std::sqrt(n * kArea_m2_per_location);
  std::mt19937 rng(static_cast<unsigned>(n));
  std::uniform_real_distribution<double> pos(0.0, side_m);
  {
    db::Database::Transaction tx(map);
    for (std::int64_t i = 0; i < n; ++i) {
      db::Location l;
      l.north_m = pos(rng);
      l.east_m = pos(rng);
      l.n_obs = 1;
      l.t_frame_s = 0.04;
      map.insert_location(l);
    }
    tx.commit();
  }
  map.checkpoint();  // the bulk load is set-up: its WAL must not be copied during the measurement
  detection::SaliencyMap saliency(map, map.add_flight("bench", "bench", 0));
  std::vector<double> us;
  long misses = 0, writes = 0;
  double t_s = 0;
  std::uniform_real_distribution<double> jitter(-1.0, 1.0);
  double sweep_n = pos(rng), sweep_e = pos(rng);
  auto frame = [&] {
    if (motion == Motion::random) {
      sweep_n = pos(rng);
      sweep_e = pos(rng);
    } else {
      sweep_e += 0.4;  // 10 m/s for 40 ms; at the area's edge, the next line 40 m further north
      if (sweep_e > side_m) sweep_e = 0, sweep_n = std::fmod(sweep_n + 40.0, side_m);
    }
    const double cn = sweep_n, ce = sweep_e;
    const geo::Polygon fp = geo::make_polygon({{cn - kFootprintN_m / 2, ce - kFootprintE_m / 2},
                                               {cn + kFootprintN_m / 2, ce - kFootprintE_m / 2},
                                               {cn + kFootprintN_m / 2, ce + kFootprintE_m / 2},
                                               {cn - kFootprintN_m / 2, ce + kFootprintE_m / 2}});
    // Five candidates: what is stored in view is seen again (bodies and false alarms are seen
    // frame after frame, with geolocation noise); the rest are new.
    std::vector<detection::SaliencyObservation> obs;
    for (const auto& l : map.locations_in_box(cn - kFootprintN_m / 2, cn + kFootprintN_m / 2, ce - kFootprintE_m / 2,
                                              ce + kFootprintE_m / 2)) {
      if (obs.size() == 5) break;
      obs.push_back({l.north_m + 0.5 * jitter(rng), l.east_m + 0.5 * jitter(rng), obs.size() % 2 == 0});
    }
    while (obs.size() < 5)
      obs.push_back({cn + jitter(rng) * kFootprintN_m / 2, ce + jitter(rng) * kFootprintE_m / 2, obs.size() % 2 == 0});
    const auto c0 = map.cache_counters();
    const auto t0 = std::chrono::steady_clock::now();
    saliency.update(t_s += 0.04, fp, obs);
    const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const auto c1 = map.cache_counters();
    misses += c1.misses - c0.misses;
    writes += c1.writes - c0.writes;
    return dt;
  };
  for (int i = 0; i < 100; ++i) frame();  // warm-up: caches and prepared statements
  misses = writes = 0;

  benchmark::RegisterBenchmark(("db_frame/" + std::to_string(n) + (motion == Motion::sweep ? "/sweep" : "/random")).c_str(), [&](benchmark::State& state) {
    for (auto _ : state) {
      const double s = frame();
      us.push_back(s * 1e6);
      state.SetIterationTime(s);
    }
  })->UseManualTime()->Iterations(o.frames)->Repetitions(1);
  struct Quiet : benchmark::BenchmarkReporter {
    bool ReportContext(const Context&) override { return true; }
    void ReportRuns(const std::vector<Run>&) override {}
  } quiet;
  benchmark::RunSpecifiedBenchmarks(&quiet);
  benchmark::ClearRegisteredBenchmarks();
  std::sort(us.begin(), us.end());
  Result r;
  r.median_us = us[us.size() / 2];
  r.p99_us = us[std::min(us.size() - 1, static_cast<std::size_t>(0.99 * us.size()))];
  r.misses_per_frame = static_cast<double>(misses) / static_cast<double>(us.size());
  r.writes_per_frame = static_cast<double>(writes) / static_cast<double>(us.size());
  map = db::Database::open_existing(file);  // release before removing
  for (const char* suffix : {"", "-wal", "-shm"}) std::filesystem::remove(file.string() + suffix);
  return r;
}

int run(const BenchDbOptions& o) {
  int argc = 1;
  char name[] = "sar-bench";
  char* argv[] = {name, nullptr};
  benchmark::Initialize(&argc, argv);
  nlohmann::json j;
  j["locations"] = nlohmann::json::array();
  j["us_per_frame_median"] = nlohmann::json::array();
  j["us_per_frame_p99"] = nlohmann::json::array();
  j["random"]["us_per_frame_median"] = nlohmann::json::array();
  j["random"]["us_per_frame_p99"] = nlohmann::json::array();
  j["cache_misses_per_frame"] = nlohmann::json::array();
  j["pages_written_per_frame"] = nlohmann::json::array();
  for (int e = 3; e <= o.max_exponent; ++e) {
    const auto n = static_cast<std::int64_t>(std::pow(10, e));
    const Result r = measure(n, o, Motion::sweep);
    const Result worst = measure(n, o, Motion::random);
    j["locations"].push_back(n);
    j["us_per_frame_median"].push_back(r.median_us);
    j["us_per_frame_p99"].push_back(r.p99_us);
    j["random"]["us_per_frame_median"].push_back(worst.median_us);
    j["random"]["us_per_frame_p99"].push_back(worst.p99_us);
    j["cache_misses_per_frame"].push_back(r.misses_per_frame);
    j["pages_written_per_frame"].push_back(r.writes_per_frame);
    if (!o.json)
      std::cout << std::setw(9) << n << " locations: sweep median " << std::fixed << std::setprecision(1)
                << r.median_us << " us, p99 " << r.p99_us << " us; random footprints median " << worst.median_us
                << " us, p99 " << worst.p99_us << " us per frame\n";
  }
  const auto& med = j["us_per_frame_median"];
  j["median_ratio_largest_to_smallest"] = med.back().get<double>() / med.front().get<double>();
  j["frames_per_size"] = o.frames;
  j["page_size_bytes"] = o.page_size_bytes;
  j["cache_mib"] = o.cache_mib;
  if (o.json) std::cout << j.dump(2) << "\n";
  else std::cout << "median at the largest / at 10^3: " << j["median_ratio_largest_to_smallest"].get<double>() << "\n";
  return 0;
}

}  // namespace

void add_bench_db_command(CLI::App& bench, Action& action) {
  auto o = std::make_shared<BenchDbOptions>();
  CLI::App* c = bench.add_subcommand("db", "Saliency-map update cost per frame against stored locations");
  c->add_flag("--json", o->json, "print JSON");
  c->add_option("--frames", o->frames, "frames measured per size");
  c->add_option("--max-exponent", o->max_exponent, "largest size 10^N (3..6)")->check(CLI::Range(3, 6));
  c->add_option("--page-size", o->page_size_bytes, "SQLite page size of the new maps, bytes")
      ->check(CLI::IsMember({512, 1024, 2048, 4096, 8192, 16384, 32768, 65536}));
  c->add_option("--cache-mib", o->cache_mib, "SQLite page cache of the map's connection, MiB")
      ->check(CLI::Range(1, 4096));
  c->add_option("--dir", o->dir, "folder for the temporary maps (default: the system's temp folder)");
  c->callback([&action, o] { action = [o] { return run(*o); }; });
}

}  // namespace sar::tools
