// Video with a telemetry log at its own rate: each frame's state interpolated from the log at the
// frame's time (position linearly, attitudes by quaternion slerp), after a configurable offset.
#pragma once

#include <sar/flight/flight.hpp>

#include <opencv2/videoio.hpp>

#include <filesystem>
#include <string>
#include <vector>

namespace sar::flight {

/// One telemetry sample (altitude above the ellipsoid, the file's datum applied).
struct TelemetrySample {
  double t_s = 0;
  geo::Geodetic position;
  geo::Attitude vehicle;
  geo::PtuAngles ptu;
  geo::GimbalAttitude gimbal;
};

/// A telemetry log: frames.csv's state columns without the files (docs/flight-format.md).
class Telemetry {
 public:
  /// Reads the CSV. Rows with a bad value, or not after the previous row's time, are left out and
  /// counted (their first reason kept); sar::InputError for a file with a bad header or no usable row.
  [[nodiscard]] static Telemetry read(const std::filesystem::path& file, const geo::VerticalDatum& datum);

  [[nodiscard]] Pointing pointing() const { return pointing_; }
  [[nodiscard]] const std::vector<TelemetrySample>& samples() const { return samples_; }
  [[nodiscard]] int rows_left_out() const { return left_out_; }
  [[nodiscard]] const std::string& first_left_out() const { return first_left_out_; }

  /// The state at `t_s` (the telemetry's clock) into `frame`; false with the reason in
  /// frame.problem when t_s is outside the log or between samples more than `max_gap_s` apart.
  bool state_at(double t_s, double max_gap_s, FrameRecord& frame) const;

 private:
  std::string file_;
  Pointing pointing_ = Pointing::ptu;
  std::vector<TelemetrySample> samples_;
  int left_out_ = 0;
  std::string first_left_out_;
};

/// Opens a video with FFmpeg (Debian's OpenCV has it), then OpenCV's own MJPEG reader; not opened
/// when neither reads it.
[[nodiscard]] cv::VideoCapture open_video(const std::filesystem::path& file);

/// Reads a telemetry log into a video flight (its pointing and, with a note, its rows left out).
void attach_telemetry(Flight& flight, const std::filesystem::path& telemetry_csv);

/// A video file as a thermal-only flight: its telemetry is `options.telemetry`, or the CSV of the
/// same name beside it; the thermal camera's calibration must be given (a video carries none).
[[nodiscard]] Flight read_video_flight(const std::filesystem::path& video, const ReadOptions& options);

}  // namespace sar::flight
