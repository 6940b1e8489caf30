// `sar mission run MISSION --out DIR`: the whole search. Validate everything, plan the scan, load
// the platform and one body detector per vehicle, fly every vehicle concurrently through
// preflight -> take-off -> transit -> scan -> return -> land (detector on during the scan), then
// merge the maps, plan the deliveries, evaluate against the truth when the platform knows it,
// and write the outputs. A frame or a plugin call that fails is counted and the mission goes on.
#include "delivery_bodies.hpp"
#include "mission.hpp"
#include "plugin_host.hpp"

#include <sar/db/database.hpp>
#include <sar/db/export.hpp>
#include <sar/executive/commands.hpp>
#include <sar/geo/error.hpp>
#include <sar/planning/plan_files.hpp>
#include <sar/tools/mission_eval.hpp>

#include <malloc.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <optional>
#include <thread>

namespace sar::executive {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

struct RunOptions {
  std::string mission, out;
  bool realtime = false, quiet = false, json = false, beside_paper = false;
  std::optional<long> seed;
};

enum class Phase { Preflight, TakeOff, Transit, Scan, Return, Land, Landed };
const char* to_string(Phase p) {
  switch (p) {
    case Phase::Preflight: return "preflight";
    case Phase::TakeOff: return "take-off";
    case Phase::Transit: return "transit";
    case Phase::Scan: return "scan";
    case Phase::Return: return "return";
    case Phase::Land: return "land";
    case Phase::Landed: return "landed";
  }
  return "?";
}

// A detector failing this many frames in a row is marked failed and no longer called.
constexpr int kFailedAfterConsecutive = 50;
// Per vehicle, the first this many dropped frames are logged one by one, the rest counted.
constexpr int kLoggedDrops = 20;

class MissionLog {
 public:
  MissionLog(const fs::path& file, bool quiet, bool tty) : out_(file), quiet_(quiet), tty_(tty) {
    if (!out_) throw RuntimeFault(file.string() + ": cannot write");
  }
  void line(double t_s, const std::string& who, const std::string& text, bool show = true) {
    std::lock_guard lock(mutex_);
    char head[64];
    std::snprintf(head, sizeof head, "[t=%8.2f s] ", t_s);
    out_ << head << who << ": " << text << "\n";
    if (show && !quiet_) std::cerr << (tty_ ? "\r\033[K" : "") << head << who << ": " << text << "\n";
  }
  void flush() {
    std::lock_guard lock(mutex_);
    out_.flush();
  }

 private:
  std::ofstream out_;
  bool quiet_, tty_;
  std::mutex mutex_;
};

// Why a measured state cannot be used (empty when it can).
std::string invalid_state(const sar_vehicle_state& s) {
  const std::pair<const char*, double> fields[] = {{"north_m", s.north_m}, {"east_m", s.east_m}, {"down_m", s.down_m},
                                                   {"roll_rad", s.roll_rad}, {"pitch_rad", s.pitch_rad},
                                                   {"yaw_rad", s.yaw_rad}, {"pan_rad", s.pan_rad}, {"tilt_rad", s.tilt_rad}};
  for (const auto& [name, v] : fields)
    if (!std::isfinite(v)) return std::string(name) + " is not finite";
  return {};
}

struct VehicleRun : EventHandler {
  std::string id;
  int platform_index = -1;
  std::size_t scan_start = 0, scan_end = 0, route_points = 0;
  std::atomic<Phase> phase{Phase::Preflight};  // read by the progress thread
  std::unique_ptr<DetectorInstance> detector;
  MissionLog* log = nullptr;
  // Counters (written by this vehicle's thread, read by the progress thread).
  std::atomic<long> frames_recorded{0}, frames_processed{0}, frames_dropped{0}, confirmed{0};
  std::atomic<double> sim_t_s{0.0};
  std::map<std::string, long> drop_reasons;
  bool detector_failed = false;
  std::string detector_failure;
  int consecutive_failures = 0;
  double detector_ms = 0, last_t_s = -1e300;
  long candidates = 0, dropped_excluded = 0;
  double wall_s = 0;

  void on_event(const sar_event& e) override {
    if (e.kind == SAR_EVENT_BODY_CONFIRMED) {
      ++confirmed;
      char text[200];
      std::snprintf(text, sizeof text, "body confirmed: location %lld at %.6f, %.6f (p_body %.2f, seen %.1f s)",
                    static_cast<long long>(e.location_id), e.lat_deg, e.lon_deg, e.p_body, e.t_frame_s);
      log->line(e.t_s, id, text);
    } else {
      log->line(e.t_s, id, std::string(e.kind == SAR_EVENT_FAULT ? "fault: " : "") + e.text,
                e.kind == SAR_EVENT_FAULT);
    }
  }

  void drop(double t_s, const std::string& reason) {
    ++frames_dropped;
    const long n = ++drop_reasons[reason.substr(0, reason.find(':'))];
    if (frames_dropped <= kLoggedDrops)
      log->line(t_s, id, "frame dropped: " + reason, frames_dropped <= 5);
    else if (n == 1)
      log->line(t_s, id, "frame dropped (new reason): " + reason);
  }

  void set_phase(Phase p, double t_s) {
    if (p == phase) return;
    phase = p;
    log->line(t_s, id, std::string("-> ") + to_string(p), false);
  }

  Phase phase_of(const sar_vehicle_state& s) const {
    if (s.route_index <= 0) return Phase::TakeOff;
    const auto i = static_cast<std::size_t>(s.route_index);
    if (i <= scan_start) return Phase::Transit;
    if (i <= scan_end) return Phase::Scan;
    if (i < route_points) return Phase::Return;
    return Phase::Land;
  }

  void fly(PlatformInstance& platform, bool realtime) {
    const auto wall0 = Clock::now();
    set_phase(Phase::Preflight, 0.0);
    for (;;) {
      sar_frame f{};
      const CallStatus st = platform.next_frame(platform_index, f);
      if (st.status == SAR_END) break;
      const double t = f.state.t_s;
      if (std::isfinite(t)) sim_t_s = t;
      if (st.status == SAR_NO_FRAME) {
        if (phase == Phase::Scan) drop(sim_t_s, "no frame: " + st.message);
        continue;
      }
      if (!st.ok()) {
        drop(sim_t_s, "platform error: " + st.message);
        continue;
      }
      set_phase(phase_of(f.state), sim_t_s);
      if (realtime) std::this_thread::sleep_until(wall0 + std::chrono::duration<double>(sim_t_s.load()));
      if (!f.thermal.data || !f.colour.data) continue;  // cameras off outside the scan
      ++frames_recorded;
      if (detector_failed) {
        drop(sim_t_s, "detector failed");
        continue;
      }
      if (!(t > last_t_s)) {
        drop(sim_t_s, "timestamp: not after the previous frame's (" + std::to_string(t) + " s <= " +
                          std::to_string(last_t_s) + " s)");
        continue;
      }
      if (const std::string why = invalid_state(f.state); !why.empty()) {
        drop(sim_t_s, "invalid state: " + why);  // never handed on: no location from a bad state
        continue;
      }
      sar_frame_result r{};
      const CallStatus d = detector->process(f, r);
      if (!d.ok()) {
        drop(sim_t_s, "detector: " + d.message);
        // A frame the detector refuses (SAR_BAD_INPUT) is the frame's fault; only failures count
        // towards giving the detector up.
        if (d.status != SAR_BAD_INPUT && ++consecutive_failures >= kFailedAfterConsecutive) {
          detector_failed = true;
          detector_failure = std::to_string(kFailedAfterConsecutive) + " frames in a row failed; last: " + d.message;
          log->line(sim_t_s, id, "detector FAILED (" + detector_failure + "); flying the mission on without it");
        }
        continue;
      }
      consecutive_failures = 0;
      last_t_s = t;
      ++frames_processed;
      detector_ms += r.total_ms;
      candidates += r.candidates;
      dropped_excluded += r.dropped_excluded;
    }
    set_phase(Phase::Landed, sim_t_s);
    wall_s = std::chrono::duration<double>(Clock::now() - wall0).count();
  }
};

nlohmann::json truth_geojson(const std::vector<PlatformInstance::TruthBody>& bodies) {
  nlohmann::json features = nlohmann::json::array();
  for (const auto& b : bodies)
    features.push_back({{"type", "Feature"},
                        {"properties", {{"id", b.id}, {"kind", b.dummy ? "dummy" : "person"}}},
                        {"geometry", {{"type", "Point"}, {"coordinates", {b.lon_deg, b.lat_deg}}}}});
  return {{"type", "FeatureCollection"}, {"features", features}};
}

void write_json(const fs::path& file, const nlohmann::json& j) { db::write_text(file, j.dump(2) + "\n"); }

// Removes what a failed setup wrote, so a bad mission leaves DIR as it was.
struct OutputGuard {
  fs::path dir;
  bool created = false, keep = false;
  ~OutputGuard() {
    std::error_code ec;
    if (keep) return;
    if (created) {
      fs::remove_all(dir, ec);
    } else {  // it was empty before
      for (const auto& e : fs::directory_iterator(dir, ec)) fs::remove_all(e.path(), ec);
    }
  }
};

int run(const RunOptions& o) {
  const auto wall0 = Clock::now();
  // Frame-sized buffers come and go every frame: keep them on the heap instead of fresh mmaps,
  // whose page faults cost 10-15 % of a mission on this virtual machine (perf).
  mallopt(M_MMAP_THRESHOLD, 256 << 20);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  const Mission m = read_mission(o.mission);
  const fs::path out = fs::absolute(o.out);
  if (fs::exists(out) && !(fs::is_directory(out) && fs::is_empty(out)))
    throw InputError(out.string() + ": exists and is not an empty directory (outputs of an earlier mission?)");
  const geo::LocalFrame frame(m.origin);
  const bool tty = ::isatty(STDERR_FILENO) != 0;

  // Plugins, and the platform (it validates its own configuration, e.g. the world file).
  const std::vector<fs::path> dirs = m.plugin_dirs.empty() ? std::vector<fs::path>{default_plugin_dir()} : m.plugin_dirs;
  const auto platform_lib = PluginLibrary::load(find_plugin(m.platform.name, dirs), SAR_PLUGIN_PLATFORM);
  const auto detector_lib = PluginLibrary::load(find_plugin(m.detector.name, dirs), SAR_PLUGIN_DETECTOR);
  nlohmann::json platform_config = m.platform.config;
  platform_config["base_dir"] = m.file.parent_path().string();
  if (o.seed) platform_config["seed"] = *o.seed;
  VehicleRun platform_events;  // the platform's own events
  platform_events.id = "platform";

  // The scan plan (before anything moves).
  planning::ScanProblem problem(frame, geo::Camera::load_yaml(m.vehicles.front().thermal_camera));
  problem.area = m.area;
  problem.no_fly = m.no_fly;
  problem.ptu = m.vehicles.front().ptu;
  for (const auto& v : m.vehicles) problem.vehicles.push_back(v.spec);
  planning::ScanPlan plan = planning::plan_scan(problem, m.scan);
  planning::evaluate_coverage(plan, problem, m.scan);

  OutputGuard guard{out, !fs::exists(out)};
  fs::create_directories(out);
  MissionLog log(out / "mission.log", o.quiet, tty);
  platform_events.log = &log;
  PlatformInstance platform(platform_lib, platform_config.dump(), &platform_events);
  write_json(out / "search-area.geojson", m.area_geojson);
  write_json(out / "excluded.geojson", m.excluded_geojson);
  planning::write_scan_files(out, plan, problem);
  log.line(0, "executive", "mission '" + m.name + "': " + std::to_string(m.vehicles.size()) + " vehicles, scan planned (" +
                               std::to_string(static_cast<int>(plan.metrics.max_flight_time_s)) + " s longest flight)");

  std::vector<std::unique_ptr<VehicleRun>> runs;
  for (std::size_t i = 0; i < m.vehicles.size(); ++i) {
    const MissionVehicle& mv = m.vehicles[i];
    const planning::VehicleScan& vs = plan.vehicles[i];
    auto run = std::make_unique<VehicleRun>();
    run->id = mv.spec.id;
    run->log = &log;
    run->scan_start = vs.scan_start;
    run->scan_end = vs.scan_end;
    run->route_points = vs.route.points.size();
    const Eigen::Vector3d home = frame.to_ned(mv.spec.home);
    nlohmann::json dc = m.detection;
    for (const auto& [k, v] : m.detector.config.items()) dc[k] = v;  // the plugin's own keys
    dc["vehicle_id"] = mv.spec.id;
    dc["mission"] = m.name;
    dc["database"] = (out / ("saliency-" + mv.spec.id + ".sqlite")).string();
    dc["origin"] = {{"lat", m.origin.lat_deg}, {"lon", m.origin.lon_deg}, {"alt_m", m.origin.alt_m}};
    dc["ground_down_m"] = home.z();
    dc["thermal_camera"] = mv.thermal_camera.string();
    dc["colour_camera"] = mv.colour_camera.string();
    dc["colour_offset_m"] = {mv.colour_offset_m.x(), mv.colour_offset_m.y(), mv.colour_offset_m.z()};
    dc["excluded_regions"] = {(out / "excluded.geojson").string()};
    dc["saliency"] = m.saliency;
    run->detector = std::make_unique<DetectorInstance>(detector_lib, dc.dump(), run.get());

    std::vector<sar_waypoint> route;
    for (std::size_t k = 0; k < vs.route.points.size(); ++k)
      route.push_back({vs.route.points[k].y(), vs.route.points[k].x(), home.z() - mv.spec.altitude_m,
                       k == 0 ? vs.route.segments.front().speed_mps : vs.route.segments[k - 1].speed_mps, 0.0});
    sar_platform_vehicle pv{};
    pv.id = run->id.c_str();
    pv.home_north_m = home.x();
    pv.home_east_m = home.y();
    pv.home_down_m = home.z();
    pv.route = route.data();
    pv.route_size = route.size();
    const std::string thermal = mv.thermal_camera.string(), colour = mv.colour_camera.string();
    pv.thermal_camera_yaml = thermal.c_str();
    pv.colour_camera_yaml = colour.c_str();
    for (int k = 0; k < 3; ++k) pv.colour_offset_m[k] = mv.colour_offset_m[k];
    pv.max_speed_mps = mv.spec.max_speed_mps;
    pv.max_accel_mps2 = mv.spec.max_accel_mps2;
    pv.max_yaw_rate_dps = mv.spec.max_yaw_rate_dps;
    pv.climb_rate_mps = mv.spec.climb_rate_mps;
    pv.frame_rate_hz = mv.frame_rate_hz;
    pv.record_after_index = static_cast<int32_t>(vs.scan_start);
    pv.record_until_index = static_cast<int32_t>(vs.scan_end);
    run->platform_index = platform.add_vehicle(pv);
    runs.push_back(std::move(run));
  }
  guard.keep = true;  // from here on, the outputs are the mission's record

  // Fly: one thread per vehicle; a progress line while they fly.
  const auto fly0 = Clock::now();
  std::atomic<bool> done{false};
  std::thread progress([&] {
    if (o.quiet) return;
    auto last_plain = Clock::now();
    while (!done) {
      std::this_thread::sleep_for(std::chrono::milliseconds(250));
      double t = 0;
      long frames = 0, confirmed = 0;
      for (const auto& r : runs) {
        t = std::max(t, r->sim_t_s.load());
        frames += r->frames_processed;
        confirmed += r->confirmed;
      }
      std::string phases;
      for (const auto& r : runs) phases += " " + r->id + ":" + to_string(r->phase.load());
      if (tty) {
        std::fprintf(stderr, "\r\033[K sim %6.1f s | %7ld frames | %3ld bodies confirmed |%s", t, frames, confirmed,
                     phases.c_str());
      } else if (Clock::now() - last_plain > std::chrono::seconds(10)) {
        last_plain = Clock::now();
        std::fprintf(stderr, "sim %.1f s, %ld frames, %ld bodies confirmed;%s\n", t, frames, confirmed, phases.c_str());
      }
    }
    if (tty) std::fprintf(stderr, "\r\033[K");
  });
  std::vector<std::thread> threads;
  for (auto& r : runs) threads.emplace_back([&, rp = r.get()] { rp->fly(platform, o.realtime); });
  for (auto& t : threads) t.join();
  done = true;
  progress.join();
  const double fly_wall_s = std::chrono::duration<double>(Clock::now() - fly0).count();

  // After the scan: close the onboard maps, merge them, export, plan deliveries.
  std::vector<fs::path> maps;
  for (auto& r : runs) {
    const CallStatus s = r->detector->finish();
    if (!s.ok()) log.line(r->sim_t_s, r->id, "detector finish failed: " + s.message);
    r->detector.reset();
    const fs::path map = out / ("saliency-" + r->id + ".sqlite");
    if (fs::exists(map)) {
      maps.push_back(map);
    } else {
      log.line(r->sim_t_s, r->id, "no onboard map (" + map.filename().string() + ") from the detector: nothing to merge");
    }
  }
  const db::ConfirmRule rule{m.scan.min_observation_s, m.p_body_threshold};
  if (maps.empty()) {
    (void)db::Database::open(out / "merged.sqlite", m.origin);  // an empty map, so every output exists
  } else {
    db::merge_maps(maps, out / "merged.sqlite", m.merge_radius_m, rule);
  }
  {
    const db::Database merged = db::Database::open_existing(out / "merged.sqlite", {.read_only = true});
    const auto bodies = merged.locations("confirmed");
    db::write_text(out / "bodies.geojson", db::to_geojson(bodies, merged.frame()));
    db::write_text(out / "bodies.kml", db::to_kml(bodies, merged.frame()));
    db::write_text(out / "bodies.csv", db::to_csv(bodies));
  }
  nlohmann::json delivery_json = nullptr;
  if (m.delivery) {
    planning::DeliveryProblem dp;
    dp.frame = frame;
    const Eigen::Vector3d base = frame.to_ned(m.delivery->base);
    dp.base = {base.y(), base.x()};
    dp.bodies = bodies_from_map((out / "merged.sqlite").string(), frame);
    dp.no_fly = m.no_fly;
    dp.vehicles = m.delivery->vehicles;
    try {
      const planning::DeliveryPlan del = planning::plan_delivery(dp);
      planning::write_delivery_files(out, del, dp);
      delivery_json = planning::to_json(del, dp);
    } catch (const InputError& e) {
      log.line(0, "executive", std::string("delivery not planned: ") + e.what());
      delivery_json = {{"error", e.what()}};
    }
  }

  // Truth and evaluation (when the platform knows the truth).
  const auto truth = platform.truth();
  nlohmann::json report = {{"mission", m.name}, {"mission_file", m.file.string()}};
  if (!truth.empty()) {
    write_json(out / "truth.geojson", truth_geojson(truth));
    const nlohmann::json evaluation = tools::evaluate_mission(out);
    for (const auto& [k, v] : evaluation.items()) report[k] = v;
  }
  long processed = 0, dropped = 0, recorded = 0;
  double sim_time = 0, detector_ms = 0;
  nlohmann::json vehicles = nlohmann::json::array();
  for (const auto& r : runs) {
    processed += r->frames_processed;
    dropped += r->frames_dropped;
    recorded += r->frames_recorded;
    sim_time = std::max(sim_time, r->sim_t_s.load());
    detector_ms += r->detector_ms;
    vehicles.push_back({{"id", r->id},
                        {"frames_recorded", r->frames_recorded.load()},
                        {"frames_processed", r->frames_processed.load()},
                        {"frames_dropped", r->frames_dropped.load()},
                        {"drop_reasons", r->drop_reasons},
                        {"detector", r->detector_failed ? "failed" : "ok"},
                        {"detector_failure", r->detector_failure},
                        {"bodies_confirmed_onboard", r->confirmed.load()},
                        {"candidates", r->candidates},
                        {"candidates_excluded", r->dropped_excluded},
                        {"flight_s", r->sim_t_s.load()},
                        {"wall_s", r->wall_s}});
  }
  report["frames_processed"] = processed;
  report["frames_dropped"] = dropped;
  report["frames_recorded"] = recorded;
  report["processing_hz"] = fly_wall_s > 0 ? static_cast<double>(processed) / fly_wall_s : 0.0;
  report["detector_ms_per_frame"] = processed ? detector_ms / static_cast<double>(processed) : 0.0;
  report["sim_time_s"] = sim_time;
  report["vehicles"] = vehicles;
  report["scan"] = planning::to_json(plan);
  report["delivery"] = delivery_json;
  report["realtime"] = o.realtime;
  report["wall_s"] = std::chrono::duration<double>(Clock::now() - wall0).count();
  report["wall_setup_s"] = std::chrono::duration<double>(fly0 - wall0).count();  // plan, plugins, world
  report["wall_flight_s"] = fly_wall_s;
  write_json(out / "report.json", report);
  log.line(sim_time, "executive", "mission complete: report.json written");
  log.flush();

  if (o.json) {
    std::cout << report.dump(2) << "\n";
  } else if (!o.quiet) {
    std::printf("\n%-10s %10s %10s %9s %10s %9s\n", "vehicle", "processed", "dropped", "bodies", "detector", "flight");
    for (const auto& v : vehicles)
      std::printf("%-10s %10ld %10ld %9ld %10s %8.0fs\n", v["id"].get<std::string>().c_str(), v["frames_processed"].get<long>(),
                  v["frames_dropped"].get<long>(), v["bodies_confirmed_onboard"].get<long>(),
                  v["detector"].get<std::string>().c_str(), v["flight_s"].get<double>());
    if (report.contains("true_positives")) {
      const auto& g = report["geolocation"];
      std::printf("\nfound %d of %d bodies, %d false positives, %d missed\n", report["true_positives"].get<int>(),
                  report["bodies_truth"].get<int>(), report["false_positives"].get<int>(), report["missed"].get<int>());
      if (!g["mean_m"].is_null())
        std::printf("geolocation error: mean %.2f m, median %.2f m, p95 %.2f m, max %.2f m; bias N %+.2f E %+.2f m; spread %.2f m\n",
                    g["mean_m"].get<double>(), g["median_m"].get<double>(), g["p95_m"].get<double>(),
                    g["max_m"].get<double>(), g["bias_north_m"].get<double>(), g["bias_east_m"].get<double>(),
                    g["spread_m"].get<double>());
    }
    std::printf("%ld frame pairs processed (%ld dropped) in %.1f s wall: %.0f Hz; %.0f s of flight simulated\n", processed,
                dropped, report["wall_s"].get<double>(), report["processing_hz"].get<double>(), sim_time);
    std::printf("outputs in %s\n", out.string().c_str());
    if (o.beside_paper && report.contains("true_positives")) {
      // Rudol & Doherty 2008, the flight test this mission simulates (../shared/docs/PAPER-NOTES.md).
      const auto& g = report["geolocation"];
      auto num = [](const nlohmann::json& v) { return v.is_null() ? NAN : v.get<double>(); };
      std::printf("\n%-18s %-22s %s\n", "", "paper (2008)", "this run");
      std::printf("%-18s %-22s %d/%d\n", "bodies found", "11/11", report["true_positives"].get<int>(),
                  report["bodies_truth"].get<int>());
      std::printf("%-18s %-22s %d\n", "false positives", "3", report["false_positives"].get<int>());
      std::printf("%-18s %-22s %.1f m (north %+.1f, east %+.1f)\n", "position bias", "about 2 m", num(g["bias_m"]),
                  num(g["bias_north_m"]), num(g["bias_east_m"]));
      std::printf("%-18s %-22s %.1f m\n", "position spread", "about 2.5 m", num(g["spread_m"]));
      std::printf("%-18s %-22s %.1f m / %.1f m\n", "error p95 / max", "-", num(g["p95_m"]), num(g["max_m"]));
      std::printf("%-18s %-22s %.0f Hz through detection, %zu vehicles\n", "frame rate", "25 Hz per vehicle",
                  report["processing_hz"].get<double>(), runs.size());
      std::printf("%-18s %-22s %.0f s wall for %.0f s of flight\n", "time", "about 10 min flight",
                  report["wall_s"].get<double>(), sim_time);
    }
  }
  return 0;
}

struct SeedsOptions {
  std::string mission, out;
  long first = 1, count = 10;
  bool json = false;
};

// The same mission over several seeds of its platform (new noise, new GPS bias per flight, new
// gusts): one output directory per seed and the table the rescue team would ask for first,
// "does it find everyone every time?".
int run_seeds(const SeedsOptions& o) {
  const fs::path out = fs::absolute(o.out);
  if (fs::exists(out) && !(fs::is_directory(out) && fs::is_empty(out)))
    throw InputError(out.string() + ": exists and is not an empty directory (outputs of an earlier run?)");
  nlohmann::json rows = nlohmann::json::array();
  if (!o.json)
    std::printf("%5s %7s %4s %7s %14s %7s %7s %7s %7s %7s\n", "seed", "found", "FP", "missed", "confirmed >5 m", "mean m",
                "p95 m", "bias m", "spread", "wall s");
  int every = 0, found = 0, truth = 0, fps = 0;
  for (long k = o.first; k < o.first + o.count; ++k) {
    RunOptions r;
    r.mission = o.mission;
    r.out = (out / ("seed-" + std::to_string(k))).string();
    r.quiet = true;
    r.seed = k;
    if (run(r) != 0) throw RuntimeFault("seed " + std::to_string(k) + ": mission failed");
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
  write_json(out / "seeds.json", summary);
  if (o.json) {
    std::cout << summary.dump(2) << "\n";
  } else {
    std::printf("every body found in %d of %ld runs; %d of %d bodies; %.2f false positives per run\n", every, o.count, found,
                truth, summary["false_positives_per_run"].get<double>());
  }
  return 0;
}

}  // namespace

void add_mission_commands(CLI::App& app, Action& action) {
  CLI::App* mission = app.add_subcommand("mission", "Fly a whole search mission");
  mission->require_subcommand(1);
  auto o = std::make_shared<RunOptions>();
  CLI::App* run_cmd = mission->add_subcommand("run", "Run a mission file (docs/mission-format.md)");
  run_cmd->add_option("MISSION", o->mission, "mission file (JSON)")->required();
  run_cmd->add_option("--out", o->out, "output directory (new or empty)")->required();
  run_cmd->add_flag("--realtime", o->realtime, "pace the mission clock to real time");
  run_cmd->add_flag("--quiet", o->quiet, "no progress or summary");
  run_cmd->add_flag("--json", o->json, "print report.json at the end");
  run_cmd->add_option("--seed", o->seed, "the platform's seed (overrides platform.config.seed)")
      ->check(CLI::Range(0L, 4294967295L));
  run_cmd->add_flag("--beside-paper", o->beside_paper, "print the figures beside the paper's flight test");
  run_cmd->callback([&action, o] { action = [o] { return run(*o); }; });
  auto so = std::make_shared<SeedsOptions>();
  CLI::App* seeds_cmd = mission->add_subcommand("seeds", "Run a mission over several platform seeds and tabulate the results");
  seeds_cmd->add_option("MISSION", so->mission, "mission file (JSON)")->required();
  seeds_cmd->add_option("--out", so->out, "output directory (new or empty): seed-K/ per run and seeds.json")->required();
  seeds_cmd->add_option("--first", so->first, "first seed")->check(CLI::Range(0L, 4294967295L));
  seeds_cmd->add_option("--count", so->count, "number of seeds")->check(CLI::Range(1L, 1000L));
  seeds_cmd->add_flag("--json", so->json, "print seeds.json at the end");
  seeds_cmd->callback([&action, so] { action = [so] { return run_seeds(*so); }; });
}

}  // namespace sar::executive
