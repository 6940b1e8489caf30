// `sar bench fleet --vehicles N...`: N vehicle processes and the ground over DDS on loopback
// (`sar mission run --processes --realtime`, DDS Security on), over a world of N strips with two
// persons each. The renderer flies at 5 frames a second so that 16 vehicles fit two cores; the
// DDS traffic is a vehicle's: its state at 4 Hz, its map's changes at 2 Hz, health at 2 Hz, each
// confirmation. Reported per N: confirmation-to-ground transit (median, p99), samples and payload
// bytes per second per vehicle, CPU in DDS against the detector, and whether the ground's map
// (built from DDS) equals the offline merge of the onboard maps.
#include <sar/db/database.hpp>
#include <sar/geo/error.hpp>
#include <sar/geo/geodesy.hpp>
#include <sar/tools/commands.hpp>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <thread>

namespace sar::tools {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

struct BenchFleetOptions {
  std::vector<int> vehicles{2, 4, 8, 16};
  std::string out;
  bool json = false;
  double timeout_s = 1200;
};

const geo::Geodetic kOrigin{55.7030, 13.4050, 60.0};
constexpr double kStripWidth_m = 40.0, kStripLength_m = 100.0;

nlohmann::json lat_lon(double north_m, double east_m) {
  const geo::Geodetic g = geo::LocalFrame(kOrigin).to_geodetic({north_m, east_m, 0.0});
  return {{"lat", g.lat_deg}, {"lon", g.lon_deg}};
}

void write_json(const fs::path& file, const nlohmann::json& j) {
  std::ofstream out(file);
  out << j.dump(1) << "\n";
  if (!out) throw RuntimeFault(file.string() + ": cannot write");
}

// N strips side by side, two persons in each (positions from a fixed sequence, not tuned).
fs::path write_world_and_mission(const fs::path& dir, int n) {
  fs::create_directories(dir);
  nlohmann::json bodies = nlohmann::json::array();
  for (int k = 0; k < n; ++k)
    for (int b = 0; b < 2; ++b) {
      const double u = std::fmod(0.618034 * (2 * k + b + 1), 1.0), v = std::fmod(0.414214 * (2 * k + b + 1), 1.0);
      nlohmann::json body = lat_lon(15 + 70 * u, kStripWidth_m * k + 8 + 24 * v);
      body["heading_deg"] = 360.0 * v;
      bodies.push_back(body);
    }
  const nlohmann::json origin = {{"lat", kOrigin.lat_deg}, {"lon", kOrigin.lon_deg}, {"alt_m", kOrigin.alt_m}};
  write_json(dir / "world.json", {{"origin", origin}, {"bodies", bodies}, {"seed", 7}});
  const double width_m = kStripWidth_m * n;
  nlohmann::json ring = nlohmann::json::array();
  for (const auto& [north, east] : std::vector<std::pair<double, double>>{{0, 0}, {0, width_m}, {kStripLength_m, width_m}, {kStripLength_m, 0}, {0, 0}}) {
    const nlohmann::json p = lat_lon(north, east);
    ring.push_back({p["lon"], p["lat"]});
  }
  const std::string camera = std::string(SAR_SOURCE_DIR) + "/data/cameras/pal-50deg.yaml";
  nlohmann::json vehicles = nlohmann::json::array();
  for (int k = 0; k < n; ++k) {
    nlohmann::json home = lat_lon(-6, kStripWidth_m * k + kStripWidth_m / 2);
    home["alt_m"] = kOrigin.alt_m;
    vehicles.push_back({{"id", "uav" + std::to_string(k + 1)},
                        {"home", home},
                        {"altitude_m", 30.0},
                        {"thermal_camera", camera},
                        {"colour_camera", camera},
                        {"colour_offset_m", {0.0, 0.12, 0.0}},
                        {"frame_rate_hz", 5}});
  }
  const fs::path mission = dir / "mission.json";
  write_json(mission, {{"name", "fleet-bench-" + std::to_string(n)},
                       {"origin", origin},
                       {"search_area", {{"type", "Polygon"}, {"coordinates", {ring}}}},
                       {"vehicles", vehicles},
                       {"platform", {{"plugin", "sim_platform"}, {"config", {{"world", "world.json"}}}}}});
  return mission;
}

// Runs this program with `args`; killed after timeout_s. @return its exit code (-1: timed out).
int run_self(const std::vector<std::string>& args, const fs::path& log, double timeout_s) {
  std::error_code ec;
  const std::string self = fs::read_symlink("/proc/self/exe", ec).string();
  if (ec) throw RuntimeFault("bench fleet: cannot find this program");
  std::vector<std::string> all = {self};
  all.insert(all.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : all) argv.push_back(a.data());
  argv.push_back(nullptr);
  const pid_t pid = ::fork();
  if (pid < 0) throw RuntimeFault("bench fleet: fork failed");
  if (pid == 0) {
    if (!std::freopen(log.c_str(), "w", stdout) || !std::freopen(log.c_str(), "a", stderr)) ::_exit(126);
    ::execv("/proc/self/exe", argv.data());  // this binary, even if a build has replaced the file since
    ::_exit(127);
  }
  const auto t0 = Clock::now();
  for (;;) {
    int status = 0;
    if (::waitpid(pid, &status, WNOHANG) == pid) return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    if (std::chrono::duration<double>(Clock::now() - t0).count() > timeout_s) {
      ::kill(pid, SIGKILL);  // its vehicles die with it (they watch their parent)
      ::waitpid(pid, nullptr, 0);
      return -1;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
}

// The ground's map against the offline merge of the onboard maps: the same locations, bit for bit.
bool same_locations(const fs::path& a, const fs::path& b) {
  const auto x = db::Database::open_existing(a, {.read_only = true}).locations();
  const auto y = db::Database::open_existing(b, {.read_only = true}).locations();
  if (x.size() != y.size()) return false;
  for (std::size_t i = 0; i < x.size(); ++i)
    if (x[i].north_m != y[i].north_m || x[i].east_m != y[i].east_m || x[i].n_obs != y[i].n_obs ||
        x[i].t_frame_s != y[i].t_frame_s || x[i].t_body_s != y[i].t_body_s || x[i].status != y[i].status)
      return false;
  return true;
}

nlohmann::json bench_one(const fs::path& dir, int n, double timeout_s) {
  const fs::path mission = write_world_and_mission(dir, n);
  const auto t0 = Clock::now();
  const int rc = run_self({"mission", "run", mission.string(), "--out", (dir / "run").string(), "--processes", "--realtime",
                           "--quiet", "--seed", "1"},
                          dir / "run.log", timeout_s);
  const double wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
  if (rc != 0) throw RuntimeFault("bench fleet: the run with " + std::to_string(n) + " vehicles ended with " +
                                  std::to_string(rc) + " (log: " + (dir / "run.log").string() + ")");
  std::ifstream in(dir / "run" / "report.json");
  const nlohmann::json report = nlohmann::json::parse(in);
  const nlohmann::json& fleet = report["fleet"];
  std::vector<fs::path> onboard;
  double samples_per_s = 0, bytes_per_s = 0, dds_cpu_s = 0, detector_cpu_s = 0;
  int landed = 0;
  for (const auto& [id, v] : fleet["vehicles"].items()) {
    onboard.push_back(dir / "run" / "vehicles" / id / ("saliency-" + id + ".sqlite"));
    samples_per_s += v["samples_per_s"].get<double>();
    bytes_per_s += v["payload_bytes_per_s"].get<double>();
    dds_cpu_s += v["dds_cpu_s"].get<double>();
    detector_cpu_s += v["detector_cpu_s"].get<double>();
    landed += v["landed"].get<bool>() ? 1 : 0;
  }
  const fs::path offline = dir / "offline-merge.sqlite";
  fs::remove(offline);
  db::merge_maps(onboard, offline, db::SaliencyRule{});
  const double per = 1.0 / n;
  return {{"vehicles", n},
          {"landed", landed},
          {"bodies_truth", report["bodies_truth"]},
          {"true_positives", report["true_positives"]},
          {"false_positives", report["false_positives"]},
          {"confirmations", fleet["confirmations_received"]},
          {"transit_median_ms", fleet["confirmation_transit_s"]["median"].is_null() ? nlohmann::json() : nlohmann::json(1000 * fleet["confirmation_transit_s"]["median"].get<double>())},
          {"transit_p99_ms", fleet["confirmation_transit_s"]["p99"].is_null() ? nlohmann::json() : nlohmann::json(1000 * fleet["confirmation_transit_s"]["p99"].get<double>())},
          {"samples_per_s_per_vehicle", samples_per_s * per},
          {"payload_bytes_per_s_per_vehicle", bytes_per_s * per},
          {"dds_cpu_s_per_vehicle", dds_cpu_s * per},
          {"detector_cpu_s_per_vehicle", detector_cpu_s * per},
          {"dds_over_detector_cpu", detector_cpu_s > 0 ? dds_cpu_s / detector_cpu_s : 0.0},
          {"flight_s", report["sim_time_s"]},
          {"wall_s", wall_s},
          {"samples_refused", fleet["samples_refused"]},
          {"live_map_equals_offline_merge", same_locations(dir / "run" / "merged.sqlite", offline)}};
}

int run(const BenchFleetOptions& o) {
  for (int n : o.vehicles)
    if (n < 1 || n > 32) throw InputError("--vehicles " + std::to_string(n) + ": 1 to 32 vehicle processes");
  const fs::path out = fs::absolute(o.out);
  std::error_code ec;
  if (fs::exists(out, ec) && !(fs::is_directory(out, ec) && fs::is_empty(out, ec)))
    throw InputError("--out " + out.string() + ": exists and is not an empty directory");
  nlohmann::json rows = nlohmann::json::array();
  for (int n : o.vehicles) {
    if (!o.json) std::fprintf(stderr, "fleet of %d: flying (real time)...\n", n);
    rows.push_back(bench_one(out / ("n" + std::to_string(n)), n, o.timeout_s));
    write_json(out / "fleet-bench.json", rows);
  }
  if (o.json) {
    std::cout << rows.dump(2) << "\n";
    return 0;
  }
  std::printf("%8s %7s %6s %11s %9s %10s %12s %9s %9s %8s %s\n", "vehicles", "found", "conf", "transit ms",
              "p99 ms", "samples/s", "bytes/s", "DDS cpu", "det cpu", "DDS/det", "live=offline");
  for (const auto& r : rows)
    std::printf("%8d %3d/%-3d %6d %11.1f %9.1f %10.1f %12.0f %8.2fs %8.2fs %8.3f %s\n", r["vehicles"].get<int>(),
                r["true_positives"].get<int>(), r["bodies_truth"].get<int>(), r["confirmations"].get<int>(),
                r["transit_median_ms"].is_null() ? NAN : r["transit_median_ms"].get<double>(),
                r["transit_p99_ms"].is_null() ? NAN : r["transit_p99_ms"].get<double>(),
                r["samples_per_s_per_vehicle"].get<double>(), r["payload_bytes_per_s_per_vehicle"].get<double>(),
                r["dds_cpu_s_per_vehicle"].get<double>(), r["detector_cpu_s_per_vehicle"].get<double>(),
                r["dds_over_detector_cpu"].get<double>(), r["live_map_equals_offline_merge"].get<bool>() ? "yes" : "NO");
  std::printf("(per vehicle; CPU seconds over the whole flight; outputs in %s)\n", out.string().c_str());
  return 0;
}

}  // namespace

void add_bench_fleet_command(CLI::App& bench, Action& action) {
  auto o = std::make_shared<BenchFleetOptions>();
  CLI::App* cmd = bench.add_subcommand(
      "fleet", "N vehicle processes and the ground over DDS on loopback: transit, traffic, DDS CPU, live map = offline merge");
  cmd->add_option("--vehicles", o->vehicles, "fleet sizes to fly, one run each")->capture_default_str()->check(CLI::Range(1, 32));
  cmd->add_option("--out", o->out, "output directory (new or empty): one run per fleet size")->required();
  cmd->add_option("--timeout", o->timeout_s, "seconds a run may take")->capture_default_str()->check(CLI::Range(10.0, 86400.0));
  cmd->add_flag("--json", o->json, "print JSON only");
  cmd->callback([&action, o] { action = [o] { return run(*o); }; });
}

}  // namespace sar::tools
