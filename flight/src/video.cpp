// Telemetry logs and their interpolation to video frame times.
#include <sar/flight/video.hpp>
#include <sar/geo/error.hpp>
#include <sar/geo/numbers.hpp>

#include "csv.hpp"

#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>

#include <algorithm>
#include <cmath>

namespace sar::flight {
namespace {

namespace fs = std::filesystem;

Eigen::Quaterniond quaternion(const geo::Attitude& a) { return Eigen::Quaterniond(geo::rotation_ned_from_body(a)); }

geo::Attitude slerp(const geo::Attitude& a, const geo::Attitude& b, double w) {
  const Eigen::Quaterniond q = quaternion(a).slerp(w, quaternion(b));
  return geo::attitude_from_rotation(q.toRotationMatrix());
}

}  // namespace

Telemetry Telemetry::read(const fs::path& file, const geo::VerticalDatum& datum) {
  const csv::Table table = csv::read(file);
  Telemetry t;
  t.file_ = file.string();
  t.pointing_ = csv::pointing_of(table);
  csv::check_columns(table, t.pointing_, {});
  for (const auto& row : table.rows) {
    std::string problem;
    const auto s = csv::parse_state(table, row, t.pointing_, problem);
    if (s && !t.samples_.empty() && !(s->t_s > t.samples_.back().t_s))
      problem = fs::path(table.file).filename().string() + " line " + std::to_string(row.line) +
                ", column t_s: not after the previous sample's";
    if (!s || !problem.empty()) {
      if (t.left_out_++ == 0) t.first_left_out_ = problem;
      continue;
    }
    TelemetrySample x;
    x.t_s = s->t_s;
    x.position = s->position;
    x.position.alt_m = datum.to_ellipsoid_m(x.position.alt_m);
    x.vehicle = s->vehicle;
    x.ptu = s->ptu;
    x.gimbal = s->gimbal;
    t.samples_.push_back(x);
  }
  if (t.samples_.size() < 2)
    throw InputError(file.string() + ": fewer than two usable samples" +
                     (t.first_left_out_.empty() ? std::string() : " (first left out: " + t.first_left_out_ + ")"));
  return t;
}

bool Telemetry::state_at(double t_s, double max_gap_s, FrameRecord& f) const {
  const std::string name = fs::path(file_).filename().string();
  if (!(t_s >= samples_.front().t_s && t_s <= samples_.back().t_s)) {
    f.problem = "no telemetry: " + name + " has none at t = " + geo::format_number(t_s) + " s (the log covers " +
                geo::format_number(samples_.front().t_s) + " to " + geo::format_number(samples_.back().t_s) + " s)";
    return false;
  }
  const auto after = std::lower_bound(samples_.begin(), samples_.end(), t_s,
                                      [](const TelemetrySample& s, double t) { return s.t_s < t; });
  const TelemetrySample& b = *after;
  const TelemetrySample& a = after == samples_.begin() ? b : *(after - 1);
  if (b.t_s - a.t_s > max_gap_s) {
    f.problem = "telemetry gap: " + name + " has a gap of " + geo::format_number(b.t_s - a.t_s) + " s at t = " +
                geo::format_number(t_s) + " s (more than " + geo::format_number(max_gap_s) + " s)";
    return false;
  }
  const double w = b.t_s > a.t_s ? (t_s - a.t_s) / (b.t_s - a.t_s) : 0.0;
  // Longitude and pan the short way round: 179.9999 to -179.9999 is 0.0002 deg, not 360.
  const double lon_deg = std::remainder(
      a.position.lon_deg + w * std::remainder(b.position.lon_deg - a.position.lon_deg, 360.0), 360.0);
  f.position = {a.position.lat_deg + w * (b.position.lat_deg - a.position.lat_deg), lon_deg,
                a.position.alt_m + w * (b.position.alt_m - a.position.alt_m)};
  f.vehicle = slerp(a.vehicle, b.vehicle, w);
  f.ptu = {a.ptu.pan_rad + w * std::remainder(b.ptu.pan_rad - a.ptu.pan_rad, 2 * M_PI),
           a.ptu.tilt_rad + w * (b.ptu.tilt_rad - a.ptu.tilt_rad)};
  const geo::Attitude g = slerp({a.gimbal.roll_rad, a.gimbal.pitch_rad, a.gimbal.yaw_rad},
                                {b.gimbal.roll_rad, b.gimbal.pitch_rad, b.gimbal.yaw_rad}, w);
  f.gimbal = {g.roll_rad, g.pitch_rad, g.yaw_rad};
  return true;
}

cv::VideoCapture open_video(const fs::path& file) {
  // Only these two backends: the others (GStreamer, image sequences) print their own errors for
  // a file that is not a video.
  cv::VideoCapture cap(file.string(), cv::CAP_FFMPEG);
  if (!cap.isOpened()) cap.open(file.string(), cv::CAP_OPENCV_MJPEG);
  return cap;
}

void attach_telemetry(Flight& f, const fs::path& file) {
  auto t = std::make_shared<Telemetry>(Telemetry::read(file, f.datum));
  f.pointing = t->pointing();
  if (t->rows_left_out() > 0)
    f.notes.push_back(file.filename().string() + ": " + std::to_string(t->rows_left_out()) +
                      " telemetry rows left out; first: " + t->first_left_out());
  f.telemetry = std::move(t);
}

Flight read_video_flight(const fs::path& video, const ReadOptions& options) {
  Flight f;
  f.path = fs::absolute(video);
  f.kind = "video";
  f.vehicle_id = options.vehicle_id.empty() ? "uav1" : options.vehicle_id;
  f.thermal_video = f.path;
  if (options.datum) f.datum = *options.datum;
  if (options.ground_alt_m) f.ground_alt_m = f.datum.to_ellipsoid_m(*options.ground_alt_m);
  if (options.thermal_camera.empty())
    throw InputError(video.string() + ": a video carries no calibration; give the thermal camera's YAML");
  f.thermal_camera.calibration = fs::absolute(options.thermal_camera);
  f.thermal_camera.camera = geo::Camera::load_yaml(options.thermal_camera);
  f.thermal_camera.intrinsics_from = "calibration " + f.thermal_camera.calibration.string();
  {
    // A video is decoded to 3 channels: equal ones are grey, others a palette.
    cv::VideoCapture cap = open_video(f.path);
    cv::Mat first;
    if (!cap.isOpened() || !cap.read(first) || first.empty())
      throw InputError(video.string() + ": not a video OpenCV can read");
    std::vector<cv::Mat> ch;
    cv::split(first, ch);
    const bool grey = ch.size() == 1 || (cv::norm(ch[0], ch[1], cv::NORM_INF) <= 2 && cv::norm(ch[1], ch[2], cv::NORM_INF) <= 2);
    f.thermal.encoding = options.thermal_encoding.value_or(grey ? ThermalEncoding::gray8 : ThermalEncoding::palette);
  }
  f.thermal.palette = options.palette.empty() ? "auto" : options.palette;
  f.thermal.mask = options.mask.empty() ? "auto" : options.mask == "none" ? "" : options.mask;
  f.time_offset_s = options.time_offset_s.value_or(0.0);
  f.max_telemetry_gap_s = options.max_telemetry_gap_s.value_or(1.0);
  fs::path telemetry = options.telemetry;
  if (telemetry.empty()) telemetry = fs::path(video).replace_extension(".csv");
  if (!fs::is_regular_file(telemetry))
    throw InputError(video.string() + ": no telemetry (looked for " + telemetry.string() + "; give the CSV)");
  attach_telemetry(f, telemetry);
  return f;
}

}  // namespace sar::flight
