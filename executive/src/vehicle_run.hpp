// One vehicle of a run: its platform index, its detector, its phase and counters, the loop that
// takes its frames from the platform and hands them to the detector, and what it records.
#pragma once

#include "plugin_host.hpp"

#include <sar/flight/recorder.hpp>
#include <sar/geo/geodesy.hpp>
#include <sar/geo/polygon.hpp>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace sar::executive {

/// mission.log, and the lines a watcher sees on the terminal.
class MissionLog {
 public:
  MissionLog(const std::filesystem::path& file, bool quiet, bool tty);
  void line(double t_s, const std::string& who, const std::string& text, bool show = true);
  void flush();
  /// Rewrites the file with its lines in time order (stable), once the run is over: simulated
  /// vehicles fly in threads of their own, each at its own pace, so lines arrive out of time order.
  /// Until then the file holds every line as it came, so a killed run leaves its log.
  void put_in_time_order();

 private:
  std::filesystem::path file_;
  std::vector<std::pair<double, std::string>> lines_;
  std::ofstream out_;
  bool quiet_, tty_;
  std::mutex mutex_;
};

enum class Phase { Preflight, TakeOff, Transit, Scan, Return, Land, Landed };
[[nodiscard]] const char* to_string(Phase p);

/// What a recording of this vehicle needs besides its frames (flight::RecordingHeader without the
/// pointing, which the first frame tells).
struct RecordPlan {
  std::filesystem::path dir;
  flight::RecordingHeader header;
};

/// The ground the vehicle's thermal camera covered, and its track, from the measured states.
struct CoverageInput {
  std::optional<geo::Camera> thermal;
  geo::CameraMounting mount;
  double ground_down_m = 0;
  const geo::TerrainGrid* terrain = nullptr;
};

struct VehicleRun : EventHandler {
  std::string id;
  int platform_index = -1;
  bool flies_route = true;     // false: a replayed recording (every frame is the scan)
  std::size_t scan_start = 0, scan_end = 0, route_points = 0;
  std::atomic<Phase> phase{Phase::Preflight};  // read by the progress thread
  std::unique_ptr<DetectorInstance> detector;
  MissionLog* log = nullptr;
  const geo::LocalFrame* frame = nullptr;
  std::optional<RecordPlan> record;
  CoverageInput coverage;
  long frames_expected = -1;
  /// A restarted vehicle (`sar vehicle run --resume`): frames up to this mission time are in its
  /// map already; the flight's frames before it go by the detector.
  double resume_after_s = -1e300;
  // Counters (written by this vehicle's thread, read by the progress thread).
  std::atomic<long> frames_recorded{0}, frames_processed{0}, frames_dropped{0}, confirmed{0};
  std::atomic<long> frames_refused{0};  // by the detector as bad input (SAR_BAD_INPUT)
  std::atomic<double> sim_t_s{0.0};
  std::map<std::string, long> drop_reasons;
  std::map<std::string, std::string> drop_examples;  // the first reason of each kind, whole
  std::vector<std::string> notes;  // what the platform said of this vehicle (INFO events)
  bool detector_failed = false;
  std::string detector_failure;
  int consecutive_failures = 0;
  std::string platform_failure;  // why the platform gave this vehicle up early; empty when it ended
  double detector_ms = 0, thermal_ms = 0, classification_ms = 0, map_ms = 0, last_t_s = -1e300;
  long candidates = 0, dropped_excluded = 0, classified_body = 0, thermal_only_frames = 0;
  double wall_s = 0;
  long frames_written = 0;  // into the recording
  std::vector<Eigen::Vector2d> track_ne_m;           // measured positions, about once a second
  std::vector<geo::Polygon> covered;                 // footprints, about twice a second
  std::function<void(const sar_event&)> on_confirmed;  // beside the log: --cot sends the body on
  /// Each frame the platform gives, before the detector sees it (`sar vehicle run` publishes the
  /// vehicle's state and map from here, on this vehicle's thread).
  std::function<void(const sar_frame&)> on_frame;

  void on_event(const sar_event& e) override;
  void drop(double t_s, const std::string& reason);
  void set_phase(Phase p, double t_s);
  [[nodiscard]] Phase phase_of(const sar_vehicle_state& s) const;
  /// Takes frames until the platform says the vehicle has landed (or its recording ends).
  void fly(PlatformInstance& platform, bool realtime);

 private:
  void record_frame(const sar_frame& f);
  void note_coverage(const sar_frame& f);
  /// Why the camera is too low over the ground to locate anything; empty when it is not.
  [[nodiscard]] std::string below_sight(const sar_frame& f) const;
  /// Why a frame sees no ground at all (its camera turned to the sky), or empty.
  [[nodiscard]] std::string above_sight(const sar_frame& f) const;
  std::unique_ptr<flight::FlightWriter> writer_;
  double last_track_t_s_ = -1e300, last_cover_t_s_ = -1e300;
};

}  // namespace sar::executive
