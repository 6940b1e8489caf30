// `sar bench detect`: frame pairs per second of the detection pipeline against full-frame Haar and
// HOG on the same colour frames, single-threaded, Google Benchmark medians after warm-up.
#include "median_collector.hpp"

#include <sar/tools/bench_scene.hpp>
#include <sar/tools/commands.hpp>

#include <benchmark/benchmark.h>
#include <nlohmann/json.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/objdetect.hpp>

#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <memory>

namespace sar::tools {

void add_bench_db_command(CLI::App& bench, Action& action);    // bench_db.cpp
void add_bench_plan_command(CLI::App& bench, Action& action);  // bench_plan.cpp
void add_bench_sim_command(CLI::App& bench, Action& action);   // bench_sim.cpp
void add_bench_fleet_command(CLI::App& bench, Action& action);  // bench_fleet.cpp

namespace {

struct BenchDetectOptions {
  bool json = false;
  std::string config_file;
  int repetitions = 5;
  double min_time_s = 0.3;
};

// The simulator's bodies: the walkers its platform draws bodies from.
std::vector<sim::PedestrianCrop> walkers() {
  const auto video = sim::vtest_avi();
  if (!video) throw InputError("vtest.avi not found (Debian opencv-doc; run scripts/setup)");
  auto out = sim::recognisable_walkers(*video, detection::BodyClassifier::default_cascade_dir());
  if (out.empty()) throw RuntimeFault("no vtest.avi walker makes the full-body cascade fire");
  return out;
}

struct Measured {
  double hz = 0;
  double classified_fraction = 0;
  double found_fraction = 0;
  int candidates = 0;
  int false_bodies = 0;  // candidates on no body that the classifier called one
  double thermal_ms = 0, classification_ms = 0;  // the detector's own per-stage timings, mean of a few calls
};

// Where a candidate's classification time goes, by its outcome: a candidate no cascade fires on
// runs every scan (3 cascades, both ends); one a cascade fires on stops at the first hit and runs
// the HOG check (when on), which recognises it or turns it down.
struct CandidateCost {
  int candidates = 0;  // candidate classifications timed
  double ms = 0;       // their wall time
  int scans = 0;       // their cascade scans
  [[nodiscard]] nlohmann::json json() const {
    return {{"classifications", candidates},
            {"ms_per_candidate", candidates ? ms / candidates : 0.0},
            {"scans_per_candidate", candidates ? double(scans) / candidates : 0.0}};
  }
};

int run(const BenchDetectOptions& o) {
  cv::setNumThreads(1);
  int argc = 1;
  char name[] = "sar-bench";
  char* argv[] = {name, nullptr};
  benchmark::Initialize(&argc, argv);
  const auto crops = walkers();

  struct Case {
    std::string name;
    BenchScene scene;
    std::unique_ptr<detection::Detector> detector;
  };
  // Medians over repetitions, wall time (single thread); each repetition runs at least min_time_s.
  auto configure = [&o](benchmark::internal::Benchmark* b) {
    b->Repetitions(o.repetitions)->ReportAggregatesOnly(true)->UseRealTime()->MinTime(o.min_time_s);
  };
  std::vector<Case> cases;
  for (int bodies : {0, 1, 3, 10})
    cases.push_back({"pal_pipeline_" + std::to_string(bodies),
                     make_bench_scene({768, 576}, {768, 576}, 50.0, 40.0, bodies, crops, 7u + bodies), nullptr});
  cases.push_back({"hires_pipeline_3", make_bench_scene({640, 512}, {3840, 2160}, 50.0, 40.0, 3, crops, 10u), nullptr});
  std::map<std::string, Measured> measured;
  CandidateCost recognised, hog_rejected, no_cascade;  // pooled over the PAL scenes' timed calls
  detection::DetectorConfig config;
  if (!o.config_file.empty()) {
    const nlohmann::json j = read_json_file(o.config_file);
    if (j.contains("thermal"))
      detection::apply_parameters(detection::thermal_parameters(), j["thermal"], o.config_file + ":thermal", config.thermal);
    if (j.contains("classifier"))
      detection::apply_parameters(detection::classifier_parameters(), j["classifier"], o.config_file + ":classifier",
                                  config.classifier);
  }
  for (auto& c : cases) {
    c.detector = std::make_unique<detection::Detector>(c.scene.rig, geo::LocalFrame(c.scene.origin),
                                                       geo::Plane::level(0), config);
    const detection::FrameResult r = c.detector->process(c.scene.pair);  // warm-up, and what it finds
    Measured& m = measured[c.name];
    constexpr double kFoundWithin_m = 1.0;  // a body's half length: the candidate is on it
    int classified = 0, found = 0;
    for (const auto& truth : c.scene.bodies_ne_m)
      for (const auto& cand : r.candidates)
        if ((cand.position_ned_m.head<2>() - truth).norm() < kFoundWithin_m) {
          ++found;
          classified += cand.classification.body();
          break;
        }
    for (const auto& cand : r.candidates) {
      bool on_body = false;
      for (const auto& truth : c.scene.bodies_ne_m)
        on_body = on_body || (cand.position_ned_m.head<2>() - truth).norm() < kFoundWithin_m;
      m.false_bodies += !on_body && cand.classification.body();
    }
    const double n = static_cast<double>(c.scene.bodies_ne_m.size());
    m.found_fraction = n ? found / n : 1.0;
    m.candidates = static_cast<int>(r.candidates.size());
    m.classified_fraction = n ? classified / n : 1.0;
    constexpr int kTimedCalls = 50;  // where the time goes; the medians below are the figures
    for (int i = 0; i < kTimedCalls; ++i) {
      const detection::FrameResult t = c.detector->process(c.scene.pair);
      m.thermal_ms += t.timings.thermal_ms / kTimedCalls;
      m.classification_ms += t.timings.classification_ms / kTimedCalls;
      if (c.name.rfind("pal_", 0) != 0) continue;
      for (const auto& cand : t.candidates) {
        if (!cand.classification.ran) continue;
        const detection::Classification& k = cand.classification;
        CandidateCost& cost = k.body() ? recognised : k.cascade_fired() ? hog_rejected : no_cascade;
        ++cost.candidates;
        cost.ms += cand.classification_ms;
        cost.scans += k.scans;
      }
    }
    configure(benchmark::RegisterBenchmark(c.name.c_str(), [&c](benchmark::State& state) {
      for (auto _ : state) benchmark::DoNotOptimize(c.detector->process(c.scene.pair));
    }));
  }
  const cv::Mat& pal_colour = cases[2].scene.pair.colour;  // the 3-body PAL frame
  detection::BodyClassifier haar(detection::BodyClassifier::default_cascade_dir(), {});
  configure(benchmark::RegisterBenchmark("pal_fullframe_haar", [&](benchmark::State& state) {
    for (auto _ : state) benchmark::DoNotOptimize(haar.full_frame_fullbody(pal_colour));
  }));
  cv::HOGDescriptor hog;
  hog.setSVMDetector(cv::HOGDescriptor::getDefaultPeopleDetector());
  cv::Mat pal_grey;
  cv::cvtColor(pal_colour, pal_grey, cv::COLOR_BGR2GRAY);
  configure(benchmark::RegisterBenchmark("pal_fullframe_hog", [&](benchmark::State& state) {
    std::vector<cv::Rect> found;
    for (auto _ : state) {
      hog.detectMultiScale(pal_grey, found);
      benchmark::DoNotOptimize(found);
    }
  }));
  MedianCollector collector;
  benchmark::RunSpecifiedBenchmarks(&collector);

  auto hz = [&](const std::string& name) {
    const auto it = collector.seconds.find(name);
    return it == collector.seconds.end() || it->second <= 0 ? 0.0 : 1.0 / it->second;
  };
  nlohmann::json j;
  j["threads"] = cv::getNumThreads();
  for (int bodies : {0, 1, 3, 10}) {
    const std::string name = "pal_pipeline_" + std::to_string(bodies);
    j["pal"]["pipeline_hz_by_bodies"][std::to_string(bodies)] = hz(name);
    j["pal"]["found_fraction_by_bodies"][std::to_string(bodies)] = measured[name].found_fraction;
    j["pal"]["classified_fraction_by_bodies"][std::to_string(bodies)] = measured[name].classified_fraction;
    j["pal"]["candidates_by_bodies"][std::to_string(bodies)] = measured[name].candidates;
    j["pal"]["false_bodies_by_bodies"][std::to_string(bodies)] = measured[name].false_bodies;
    j["pal"]["thermal_ms_by_bodies"][std::to_string(bodies)] = measured[name].thermal_ms;
    j["pal"]["classification_ms_by_bodies"][std::to_string(bodies)] = measured[name].classification_ms;
  }
  j["pal"]["pipeline_hz"] = hz("pal_pipeline_3");
  j["pal"]["candidate_classification"]["recognised"] = recognised.json();
  j["pal"]["candidate_classification"]["hog_rejected"] = hog_rejected.json();
  j["pal"]["candidate_classification"]["no_cascade_fired"] = no_cascade.json();
  // One scan's cost where every scan runs and nothing else: what each candidate the cascades miss pays per scan.
  j["pal"]["candidate_classification"]["ms_per_scan_no_cascade_fired"] =
      no_cascade.scans ? no_cascade.ms / no_cascade.scans : 0.0;
  j["pal"]["fullframe_haar_hz"] = hz("pal_fullframe_haar");
  j["pal"]["fullframe_hog_hz"] = hz("pal_fullframe_hog");
  j["pal"]["speedup_vs_haar"] = hz("pal_fullframe_haar") > 0 ? hz("pal_pipeline_3") / hz("pal_fullframe_haar") : 0.0;
  j["pal"]["speedup_vs_hog"] = hz("pal_fullframe_hog") > 0 ? hz("pal_pipeline_3") / hz("pal_fullframe_hog") : 0.0;
  j["hires"]["pipeline_hz"] = hz("hires_pipeline_3");
  j["hires"]["found_fraction"] = measured["hires_pipeline_3"].found_fraction;
  j["hires"]["classified_fraction"] = measured["hires_pipeline_3"].classified_fraction;
  j["hires"]["candidates"] = measured["hires_pipeline_3"].candidates;
  j["hires"]["false_bodies"] = measured["hires_pipeline_3"].false_bodies;
  j["hires"]["thermal_ms"] = measured["hires_pipeline_3"].thermal_ms;
  j["hires"]["classification_ms"] = measured["hires_pipeline_3"].classification_ms;
  if (o.json) {
    std::cout << j.dump(2) << "\n";
  } else {
    std::cout << std::fixed << std::setprecision(1) << "PAL pipeline (3 bodies): " << j["pal"]["pipeline_hz"].get<double>()
              << " pairs/s; full-frame Haar " << j["pal"]["fullframe_haar_hz"].get<double>() << " /s, HOG "
              << j["pal"]["fullframe_hog_hz"].get<double>() << " /s; speed-up vs Haar "
              << j["pal"]["speedup_vs_haar"].get<double>() << "x; hires pipeline " << j["hires"]["pipeline_hz"].get<double>()
              << " pairs/s\n"
              << j.dump(2) << "\n";
  }
  return 0;
}

}  // namespace

void add_bench_commands(CLI::App& app, Action& action) {
  CLI::App* bench = app.add_subcommand("bench", "Benchmarks (Google Benchmark, medians, single-threaded)");
  bench->require_subcommand(1);
  auto o = std::make_shared<BenchDetectOptions>();
  CLI::App* detect = bench->add_subcommand("detect", "Detection pipeline vs full-frame Haar and HOG");
  detect->add_flag("--json", o->json, "print JSON only");
  detect->add_option("--config", o->config_file, "JSON {thermal: {...}, classifier: {...}} (docs/detection-config.md)");
  detect->add_option("--repetitions", o->repetitions, "repetitions per benchmark (median reported)")
      ->check(CLI::Range(2, 1000));  // one repetition has no median
  detect->add_option("--min-time", o->min_time_s, "least seconds per repetition");
  detect->callback([&action, o] { action = [o] { return run(*o); }; });
  add_bench_db_command(*bench, action);
  add_bench_plan_command(*bench, action);
  add_bench_sim_command(*bench, action);
  add_bench_fleet_command(*bench, action);
}

}  // namespace sar::tools
