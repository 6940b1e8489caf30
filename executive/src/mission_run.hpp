// The stages of a run, in the order of docs/architecture.md's data flow: validate (the mission,
// the output folder), load plugins (the platform validates its own configuration), plan (when the
// platform flies routes), add the vehicles, fly, merge the maps, deliver, evaluate, report. Each
// stage is a function; `sar mission run`, `sar mission seeds` and `sar detect` are these stages.
#pragma once

#include "mission.hpp"
#include "plugin_host.hpp"
#include "vehicle_run.hpp"

#include <sar/planning/scan.hpp>

#include <chrono>
#include <filesystem>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

namespace CLI {
class App;
}

namespace sar::executive {

struct RunOptions {
  std::string out;
  bool realtime = false, quiet = false, json = false, beside_paper = false;
  std::optional<long> seed;
  std::string record;  ///< --record DIR: the flight of every vehicle in the project's format
  std::string cot;     ///< --cot udp://HOST:PORT: each confirmed body as Cursor on Target
  std::string basemap;  ///< --basemap FILE: an orthophoto GeoTIFF under map.png (over the mission's)
  std::string command = "mission run";  ///< for the report and the summary
  /// When set, only this vehicle flies (`sar vehicle run`); the others are still added to the
  /// platform, so that each vehicle's random draws are those of the whole mission's run.
  std::string only_vehicle;
  /// Against the truth, when the platform has one: the figures (tools::evaluate_mission in the
  /// `sar` binary; none in the onboard binary, which leaves truth.geojson for `sar eval mission`).
  std::function<nlohmann::json(const std::filesystem::path& outdir)> evaluate_truth;
};

/// The output folder: new, or empty (InputError otherwise). While `keep` is false, leaving the
/// scope removes what the run wrote, so a run that fails to start leaves the folder as it was.
class OutputFolder {
 public:
  explicit OutputFolder(const std::string& path);
  ~OutputFolder();
  OutputFolder(const OutputFolder&) = delete;
  OutputFolder& operator=(const OutputFolder&) = delete;
  [[nodiscard]] const std::filesystem::path& dir() const { return dir_; }
  void keep() { keep_ = true; }

 private:
  std::filesystem::path dir_;
  bool created_ = false, keep_ = false;
};

/// The loaded plugins and the platform instance.
struct Plugins {
  std::shared_ptr<PluginLibrary> platform_library, detector_library;
  std::unique_ptr<PlatformInstance> platform;
  bool flies_routes = true;
};

/// Loads both plugins from the mission's directories and creates the platform (which validates
/// its configuration: the world, the recordings). `platform_events` receives its events.
[[nodiscard]] Plugins load_plugins(const Mission& mission, const RunOptions& options, EventHandler* platform_events);

/// The scan plan with its coverage check, written into `out` as the QGroundControl plans and
/// route files; nothing when the platform replays recordings (the recorded track is what was flown).
[[nodiscard]] std::optional<planning::ScanPlan> plan(const Mission& mission, const Plugins& plugins,
                                                     const std::filesystem::path& out);

/// Each vehicle whose colour camera shows a body, at its scan altitude and pointing, shorter than
/// the colour check confirms (kLeastConfirmedBody_px): one warning naming it and the highest
/// altitude that would do. Nothing for replayed flights.
[[nodiscard]] std::vector<std::string> resolution_warnings(const Mission& mission, const Plugins& plugins);

/// Vehicles flying routes whose homes lie closer than 10 m to each other: each pair, with the distance.
[[nodiscard]] std::vector<std::string> shared_home_warnings(const Mission& mission, const Plugins& plugins);

/// Says each of those warnings before take-off: in the log as `who`, on stderr when the run is
/// quiet (a warning is not progress), and in `notes` (report.json's).
void warn_before_flight(const Mission& mission, const Plugins& plugins, MissionLog& log,
                        const std::string& who, bool quiet, std::vector<std::string>& notes);

/// Refuses (sar::InputError naming the vehicle and the file) a flight whose homes lie more than
/// 30 m off the mission's terrain: a DEM in feet, or of another vertical datum.
void refuse_homes_off_terrain(const Mission& m, const Plugins& plugins, const geo::LocalFrame& frame,
                              const geo::TerrainGrid* terrain);

/// One VehicleRun per mission vehicle: its detector (config from the mission), its platform
/// vehicle (route from the plan), its recording when asked. Vehicles the plan gives no lines stay
/// on the ground: no run.
[[nodiscard]] std::vector<std::unique_ptr<VehicleRun>> add_vehicles(const Mission& mission,
                                                                   const std::optional<planning::ScanPlan>& plan,
                                                                   Plugins& plugins, const std::filesystem::path& out,
                                                                   const RunOptions& options, MissionLog& log,
                                                                   const geo::LocalFrame& frame,
                                                                   const geo::TerrainGrid* terrain);

/// Flies every vehicle on its own thread, with a progress line (a bar when the frame count is
/// known) on a terminal. @return the wall time of the flight, seconds.
double fly(std::vector<std::unique_ptr<VehicleRun>>& vehicles, PlatformInstance& platform, const RunOptions& options);

/// Finishes the detectors (each closes its onboard map). @return the maps there are.
[[nodiscard]] std::vector<std::filesystem::path> close_maps(std::vector<std::unique_ptr<VehicleRun>>& vehicles,
                                                            const std::filesystem::path& out, MissionLog& log);
/// Merges the maps into merged.sqlite (db::merge_maps) and writes the bodies' files.
void merge(const std::vector<std::filesystem::path>& maps, const Mission& mission, const std::filesystem::path& out);

/// Plans the supply deliveries from merged.sqlite (null when the mission has no delivery base);
/// a refusal is logged at end_s, when every vehicle is down.
[[nodiscard]] nlohmann::json deliver(const Mission& mission, const std::filesystem::path& out,
                                     MissionLog& log, double end_s);

/// Against the platform's truth when it has one (truth.geojson; the figures and errors.png through
/// `options.evaluate_truth`); the map picture always. @return the evaluation's keys (empty without).
[[nodiscard]] nlohmann::json evaluate(Plugins& plugins, const std::filesystem::path& out, const RunOptions& options);

/// The mission's own files in `out`: search area and excluded regions (GeoJSON, KML), map.json.
void write_mission_files(const Mission& mission, const std::filesystem::path& out, const geo::LocalFrame& frame,
                         const std::filesystem::path& basemap);
/// The basemap the map is drawn on: --basemap (checked) over the mission's.
[[nodiscard]] std::filesystem::path resolve_basemap(const Mission& mission, const RunOptions& options);

struct RunClock {
  std::chrono::steady_clock::time_point wall0, fly0;  ///< the run's start, the flight's start
  double fly_wall_s = 0;
};
/// After merge(): deliveries, bodies.gpx, track.geojson, the evaluation and report.json, and the
/// summary. @return the process exit code.
int finish_run(const Mission& mission, const RunOptions& options, const std::filesystem::path& out, Plugins& plugins,
               const std::optional<planning::ScanPlan>& scan, std::vector<std::unique_ptr<VehicleRun>>& vehicles,
               MissionLog& log, const nlohmann::json& platform_notes, const RunClock& clock,
               const nlohmann::json& report_extra = nlohmann::json::object());

/// Runs every stage into `options.out` (new or empty). @return the process exit code.
int run_mission(const Mission& mission, const RunOptions& options);
/// The same into a folder the caller has made and may have written into already.
int run_mission(const Mission& mission, const RunOptions& options, OutputFolder& folder);

/// The options of the commands that fly or replay a mission for what goes out: --cot, --basemap.
void add_output_options(CLI::App* cmd, RunOptions& o);

}  // namespace sar::executive
