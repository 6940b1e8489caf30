// The per-vehicle loop of a run: platform -> (record) -> checks -> detector, with every dropped
// frame counted and its reason logged.
#include "vehicle_run.hpp"

#include <sar/geo/error.hpp>
#include <sar/geo/numbers.hpp>
#include <sar/geo/polygon.hpp>
#include <sar/geo/projection.hpp>

#include <opencv2/core.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <thread>

namespace sar::executive {
namespace {

using Clock = std::chrono::steady_clock;

// A detector failing this many frames in a row is marked failed and no longer called.
constexpr int kFailedAfterConsecutive = 50;
// A platform whose clock stops (it errs on every call, or serves frames or ticks of one time)
// would keep a vehicle thread spinning for ever: after this many such calls in a row the vehicle
// is lost.
constexpr int kPlatformStuckAfterConsecutive = 10'000;
// Per vehicle, the first this many dropped frames are logged one by one, the rest counted.
constexpr int kLoggedDrops = 20;
// How often the track and the covered ground are sampled (mission seconds).
constexpr double kTrackPeriod_s = 1.0, kCoverPeriod_s = 0.5;

// Why a measured state cannot be used (empty when it can).
std::string invalid_state(const sar_frame& f) {
  const sar_vehicle_state& s = f.state;
  const std::pair<const char*, double> fields[] = {{"north_m", s.north_m}, {"east_m", s.east_m}, {"down_m", s.down_m},
                                                   {"roll_rad", s.roll_rad}, {"pitch_rad", s.pitch_rad},
                                                   {"yaw_rad", s.yaw_rad}, {"pan_rad", s.pan_rad}, {"tilt_rad", s.tilt_rad},
                                                   {"gimbal_roll_rad", f.gimbal_roll_rad},
                                                   {"gimbal_pitch_rad", f.gimbal_pitch_rad},
                                                   {"gimbal_yaw_rad", f.gimbal_yaw_rad}};
  for (const auto& [name, v] : fields)
    if (!std::isfinite(v)) return std::string(name) + " is not finite";
  return {};
}

cv::Mat mat_of(const sar_image_view& v) {
  if (!v.data || v.width_px <= 0 || v.height_px <= 0) return {};
  const int type = v.format == SAR_PIXEL_GRAY8 ? CV_8UC1 : v.format == SAR_PIXEL_GRAY16 ? CV_16UC1 : CV_8UC3;
  if (v.stride_bytes < v.width_px * static_cast<int>(CV_ELEM_SIZE(type))) return {};
  return cv::Mat(v.height_px, v.width_px, type, const_cast<uint8_t*>(v.data), static_cast<std::size_t>(v.stride_bytes));
}

geo::CameraPose pose_of(const sar_frame& f, const geo::CameraMounting& mount) {
  const geo::VehiclePose v{{f.state.north_m, f.state.east_m, f.state.down_m},
                           {f.state.roll_rad, f.state.pitch_rad, f.state.yaw_rad}};
  if (f.gimbal_world) return geo::camera_pose_from_gimbal(v, {f.gimbal_roll_rad, f.gimbal_pitch_rad, f.gimbal_yaw_rad}, mount);
  return geo::camera_pose(v, {f.state.pan_rad, f.state.tilt_rad}, mount);
}

}  // namespace

MissionLog::MissionLog(const std::filesystem::path& file, bool quiet, bool tty)
    : file_(file), out_(file), quiet_(quiet), tty_(tty) {
  if (!out_) throw RuntimeFault(file.string() + ": cannot write");
}

void MissionLog::line(double t_s, const std::string& who, const std::string& text, bool show) {
  std::lock_guard lock(mutex_);
  char head[64];
  std::snprintf(head, sizeof head, "[t=%8.2f s] ", t_s);
  out_ << head << who << ": " << text << "\n";
  lines_.emplace_back(t_s, head + who + ": " + text + "\n");
  if (show && !quiet_) std::cerr << (tty_ ? "\r\033[K" : "") << head << who << ": " << text << "\n";
}

void MissionLog::flush() {
  std::lock_guard lock(mutex_);
  out_.flush();
}

void MissionLog::put_in_time_order() {
  std::lock_guard lock(mutex_);
  out_.flush();
  std::stable_sort(lines_.begin(), lines_.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  const std::filesystem::path sorted = file_.string() + ".sorting";
  std::error_code error;
  {
    std::ofstream out(sorted);
    for (const auto& l : lines_) out << l.second;
    out.flush();
    if (!out) error = std::make_error_code(std::errc::io_error);
  }
  // The log as it came stays until the sorted one replaces it whole; a failure keeps it.
  if (!error) std::filesystem::rename(sorted, file_, error);
  if (error) {
    std::filesystem::remove(sorted, error);
    std::cerr << "warning: " << file_.string()
              << ": left in the order its lines came (could not rewrite it)\n";
    return;
  }
  out_.close();
  out_.open(file_, std::ios::app);
  if (!out_) std::cerr << "warning: " << file_.string() << ": cannot write to it again\n";
}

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

void VehicleRun::on_event(const sar_event& e) {
  if (e.kind == SAR_EVENT_BODY_CONFIRMED) {
    ++confirmed;
    char text[200];
    std::snprintf(text, sizeof text, "body confirmed: location %lld at %.6f, %.6f (p_body %.2f, seen %.1f s)",
                  static_cast<long long>(e.location_id), e.lat_deg, e.lon_deg, e.p_body, e.t_frame_s);
    log->line(e.t_s, id, text);
    if (on_confirmed) on_confirmed(e);
  } else {
    const std::string text(e.text, strnlen(e.text, sizeof e.text));
    if (e.kind == SAR_EVENT_INFO) notes.push_back(text);
    log->line(e.t_s, id, std::string(e.kind == SAR_EVENT_FAULT ? "fault: " : "") + text, e.kind == SAR_EVENT_FAULT);
  }
}

void VehicleRun::drop(double t_s, const std::string& reason) {
  ++frames_dropped;
  // Counted by kind: "invalid state", "detector", ...; a platform's "no frame" by its own kind
  // ("no frame: bad value", "no frame: missing image", ...).
  std::size_t end = reason.find(':');
  if (reason.rfind("no frame: ", 0) == 0 && reason.find(':', 10) != std::string::npos) end = reason.find(':', 10);
  const std::string kind = reason.substr(0, end);
  const long n = ++drop_reasons[kind];
  if (n == 1) drop_examples[kind] = reason;
  if (frames_dropped <= kLoggedDrops)
    log->line(t_s, id, "frame dropped: " + reason, frames_dropped <= 5);
  else if (n == 1)
    log->line(t_s, id, "frame dropped (new reason): " + reason);
}

void VehicleRun::set_phase(Phase p, double t_s) {
  if (p == phase) return;
  phase = p;
  log->line(t_s, id, std::string("-> ") + to_string(p), false);
}

Phase VehicleRun::phase_of(const sar_vehicle_state& s) const {
  if (!flies_route) return Phase::Scan;  // a recording holds the scan only
  if (s.route_index <= 0) return Phase::TakeOff;
  const auto i = static_cast<std::size_t>(s.route_index);
  if (i <= scan_start) return Phase::Transit;
  if (i <= scan_end) return Phase::Scan;
  if (i < route_points) return Phase::Return;
  return Phase::Land;
}

void VehicleRun::record_frame(const sar_frame& f) {
  if (!record) return;
  if (!writer_) {
    record->header.pointing = f.gimbal_world ? flight::Pointing::gimbal_world : flight::Pointing::ptu;
    record->header.thermal_encoding =
        f.thermal.format == SAR_PIXEL_GRAY16 ? flight::ThermalEncoding::gray16 : flight::ThermalEncoding::gray8;
    writer_ = std::make_unique<flight::FlightWriter>(record->dir, record->header);
  }
  const Eigen::Vector3d ned(f.state.north_m, f.state.east_m, f.state.down_m);
  const geo::Geodetic g = ned.allFinite() ? frame->to_geodetic(ned) : geo::Geodetic{NAN, NAN, NAN};
  // The image as handed over, even a truncated one: the replay meets what the live run met.
  writer_->add(f.state.t_s, mat_of(f.thermal), mat_of(f.colour), g,
               {f.state.roll_rad, f.state.pitch_rad, f.state.yaw_rad}, {f.state.pan_rad, f.state.tilt_rad},
               {f.gimbal_roll_rad, f.gimbal_pitch_rad, f.gimbal_yaw_rad});
  ++frames_written;
}

std::string VehicleRun::below_sight(const sar_frame& f) const {
  // A camera at or under the ground it would locate on sees nothing of it: a wrong ground height
  // (a recording's ground_alt_m, --ground-alt) would otherwise make every position a wrong one.
  constexpr double kMinHeight_m = 2.0;
  double ground_down_m = coverage.ground_down_m;
  if (coverage.terrain) {
    const double up = coverage.terrain->height_up_m(f.state.north_m, f.state.east_m);
    if (!std::isfinite(up)) return {};  // off the grid: the detector's ray decides
    ground_down_m = -up;
  }
  const double height_m = ground_down_m - f.state.down_m;
  if (height_m >= kMinHeight_m) return {};
  if (height_m < 0)
    return "the camera is " + geo::format_number(-height_m) +
           " m below the ground (is the ground height right?)";
  return "the camera is only " + geo::format_number(height_m) + " m above the ground (at least " +
         geo::format_number(kMinHeight_m) + " m; is the ground height right?)";
}

std::string VehicleRun::above_sight(const sar_frame& f) const {
  // A camera turned up (a gimbal pitch of +90, a tilt of 0 on a PTU mounted upside down) sees no
  // ground: such a frame searched nothing, and counting it processed reads as "nothing there".
  if (!coverage.thermal) return {};
  const geo::Camera& cam = *coverage.thermal;
  const geo::CameraPose pose = pose_of(f, coverage.mount);
  const double w = cam.width_px(), h = cam.height_px();
  constexpr double kLeastDown = 0.017;  // one degree below the horizon
  for (const Eigen::Vector2d& px :
       {Eigen::Vector2d(0, 0), Eigen::Vector2d(w - 1, 0), Eigen::Vector2d(0, h - 1),
        Eigen::Vector2d(w - 1, h - 1), Eigen::Vector2d(0.5 * (w - 1), 0.5 * (h - 1))})
    if (geo::pixel_ray(cam, pose, px).direction_ned.z() > kLeastDown) return {};
  return "no ground in view: the thermal camera looks at the sky (no corner of its view points below the "
         "horizon)";
}

void VehicleRun::note_coverage(const sar_frame& f) {
  const double t = f.state.t_s;
  if (t - last_track_t_s_ >= kTrackPeriod_s) {
    track_ne_m.emplace_back(f.state.north_m, f.state.east_m);
    last_track_t_s_ = t;
  }
  if (!coverage.thermal || t - last_cover_t_s_ < kCoverPeriod_s) return;
  last_cover_t_s_ = t;
  const geo::CameraPose pose = pose_of(f, coverage.mount);
  // The ground within 300 m (an oblique view's far edge says little of what was searched).
  constexpr double kReach_m = 300.0;
  // On an elevation model, only where the rays meet it: no candidate is located beyond its edge or
  // in its holes, so that ground was not searched (rays cut at the reach counted 40 times the
  // area of a DEM under half the view).
  const geo::Polygon seen =
      coverage.terrain
          ? geo::footprint_met_on_terrain(*coverage.thermal, pose, *coverage.terrain, 4, kReach_m)
          : geo::footprint_met_on_plane(*coverage.thermal, pose, geo::Plane::level(coverage.ground_down_m), 4,
                                        kReach_m);
  // Under a square metre (a view at the horizon, or from barely above the ground) covers nothing
  // worth drawing, and the GeoJSON writers refuse rings that small.
  if (seen.outer().size() >= 4 && geo::area_m2(seen) >= 1.0) covered.push_back(seen);
}

void VehicleRun::fly(PlatformInstance& platform, bool realtime) {
  const auto wall0 = Clock::now();
  auto pace0 = wall0;  // the real-time clock's origin
  bool resumed = false;
  set_phase(Phase::Preflight, 0.0);
  int stuck_calls = 0;
  std::int64_t last_frame_index = -1;
  for (;;) {
    sar_frame f{};
    CallStatus st;
    try {
      st = platform.next_frame(platform_index, f);
    } catch (const std::exception& e) {
      platform_failure = e.what();
      break;
    }
    if (st.status == SAR_END) break;
    const double t = f.state.t_s;
    // Progress is the clock moving, or a frame (or a dropped one) counted past the last: a
    // recording's rows without a time (10 000 in a row) are frames dropped one by one, not a
    // platform stuck. Errors never count: a plugin failing every call with a rising index is lost.
    const bool clock_moved = std::isfinite(t) && t > sim_t_s;
    const bool frames_moved = (st.ok() || st.status == SAR_NO_FRAME) && f.frame_index > last_frame_index;
    if (clock_moved) sim_t_s = t;  // the vehicle's clock: the latest time seen, never back
    last_frame_index = std::max(last_frame_index, f.frame_index);
    stuck_calls = clock_moved || frames_moved ? 0 : stuck_calls + 1;
    if (stuck_calls >= kPlatformStuckAfterConsecutive) {
      platform_failure = std::to_string(kPlatformStuckAfterConsecutive) +
                         " calls in a row without its clock or its frame index moving; last: " +
                         (st.message.empty() ? "no frame" : st.message);
      break;
    }
    if (st.status == SAR_NO_FRAME) {
      if (phase == Phase::Scan || !flies_route) drop(sim_t_s, "no frame: " + st.message);
      continue;
    }
    if (!st.ok()) {
      drop(sim_t_s, "platform error: " + st.message);
      continue;
    }
    set_phase(phase_of(f.state), sim_t_s);
    if (on_frame) on_frame(f);
    if (std::isfinite(t) && t <= resume_after_s) {  // flown before the restart: in the map
      resumed = true;
      continue;
    }
    if (resumed) {  // the real-time clock goes on from here, not from the restart's take-off
      pace0 = Clock::now() - std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(sim_t_s.load()));
      resumed = false;
    }
    if (realtime) std::this_thread::sleep_until(pace0 + std::chrono::duration<double>(sim_t_s.load()));
    if (!f.thermal.data) continue;  // cameras off outside the scan
    ++frames_recorded;
    try {
      record_frame(f);
    } catch (const InputError& e) {
      log->line(sim_t_s, id, std::string("recording stopped: ") + e.what());
      record.reset();
      writer_.reset();
    }
    if (detector_failed) {
      drop(sim_t_s, "detector failed");
      continue;
    }
    if (!(t > last_t_s)) {
      drop(sim_t_s, "timestamp: not after the previous frame's (" + std::to_string(t) + " s <= " +
                        std::to_string(last_t_s) + " s)");
      continue;
    }
    if (const std::string why = invalid_state(f); !why.empty()) {
      drop(sim_t_s, "invalid state: " + why);  // never handed on: no location from a bad state
      continue;
    }
    if (const std::string why = below_sight(f); !why.empty()) {
      drop(sim_t_s, "invalid state: " + why);
      continue;
    }
    if (const std::string why = above_sight(f); !why.empty()) {
      drop(sim_t_s, why);
      continue;
    }
    sar_frame_result r{};
    const CallStatus d = detector->process(f, r);
    if (!d.ok()) {
      drop(sim_t_s, "detector: " + d.message);
      frames_refused += d.status == SAR_BAD_INPUT;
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
    thermal_only_frames += f.colour.data ? 0 : 1;
    detector_ms += r.total_ms;
    thermal_ms += r.thermal_ms;
    classification_ms += r.classification_ms;
    map_ms += r.map_ms;
    candidates += r.candidates;
    classified_body += r.classified_body;
    dropped_excluded += r.dropped_excluded;
    note_coverage(f);
  }
  if (!platform_failure.empty())
    log->line(sim_t_s, id, "platform FAILED for this vehicle (" + platform_failure + "); it is lost");
  set_phase(Phase::Landed, sim_t_s);
  writer_.reset();
  wall_s = std::chrono::duration<double>(Clock::now() - wall0).count();
}

}  // namespace sar::executive
