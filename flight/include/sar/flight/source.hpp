// A flight's frames, one at a time, ready for detection: images decoded, a palette image turned
// into warmth, burned-in overlays filled, the state of each frame (interpolated for video); or
// the reason a frame cannot be used.
#pragma once

#include <sar/flight/flight.hpp>
#include <sar/flight/palette.hpp>

#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>

#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace sar::flight {

struct LoadedFrame {
  std::int64_t index = 0;  ///< position in the flight
  FrameRecord record;      ///< time and measured state
  cv::Mat thermal;         ///< CV_8UC1 warmth or CV_16UC1 counts, overlays filled
  cv::Mat colour;          ///< CV_8UC3, or empty: no colour frame (thermal-only)
  std::string dropped;     ///< non-empty: unusable, and why (file, row, column)
};

class FrameSource {
 public:
  /// Prepares the flight: recovers the palette (from up to 12 frames across the flight) and finds
  /// or reads the overlay mask. sar::InputError names the flight when that fails.
  explicit FrameSource(Flight flight);

  /// The next frame, or nothing after the last.
  [[nodiscard]] std::optional<LoadedFrame> next();

  [[nodiscard]] const Flight& flight() const { return flight_; }
  /// Frames the flight holds (-1: a video of unknown length).
  [[nodiscard]] long expected_frames() const;
  /// What preparing the flight found (the palette, the mask), for the report.
  [[nodiscard]] const std::vector<std::string>& notes() const { return notes_; }
  [[nodiscard]] const cv::Mat& overlay_mask() const { return mask_; }

 private:
  [[nodiscard]] std::optional<cv::Mat> raw_thermal(const FrameRecord& r, std::string& why) const;
  [[nodiscard]] cv::Mat warmth(const cv::Mat& raw, std::string& why) const;
  void prepare();
  std::vector<cv::Mat> sample_thermal(int count);

  Flight flight_;
  std::optional<Palette> palette_;
  cv::Mat mask_;
  std::vector<std::string> notes_;
  std::size_t next_ = 0;
  std::unique_ptr<cv::VideoCapture> thermal_video_, colour_video_;
  std::int64_t video_frame_ = 0;
};

}  // namespace sar::flight
