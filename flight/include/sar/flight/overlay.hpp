// Pixels of a recording that are not the scene: burned-in text and logos (a drone's on-screen
// data, a camera maker's logo) and letterbox borders. They are found, or read from a mask, and
// filled from their surroundings before detection so that they never become candidates.
#pragma once

#include <opencv2/core.hpp>

#include <filesystem>
#include <string>
#include <vector>

namespace sar::flight {

/// What find_overlay found (masks are CV_8UC1, 255 = not the scene).
struct OverlayMask {
  cv::Mat mask;          ///< empty when nothing was found
  int static_pixels = 0; ///< pixels that kept their value while the scene moved
  int border_rows = 0, border_cols = 0;  ///< letterbox rows (top + bottom), pillarbox columns
  std::string note;      ///< what could not be decided, for the report
};

/// Finds overlays from frames of one stream taken at different places: a pixel that keeps its
/// value (within a few grey levels) in every frame while most of the image changes is burned in;
/// full rows or columns at the edges that are one flat value in every frame are letterbox. Needs
/// at least three frames; with fewer, or when the scene itself hardly moves, nothing is masked
/// for burned-in text (the note says why) and only letterbox borders are found.
[[nodiscard]] OverlayMask find_overlay(const std::vector<cv::Mat>& frames);

/// A mask from a file: an image (non-zero = not the scene) of `size`. sar::InputError names the
/// file when it cannot be read or has another size.
[[nodiscard]] cv::Mat read_mask(const std::filesystem::path& file, cv::Size size);

/// A mask of rectangles [x, y, width, height] in pixels (clipped to `size`).
[[nodiscard]] cv::Mat mask_of_rectangles(const std::vector<cv::Rect>& rectangles, cv::Size size);

/// Fills the masked pixels of an 8- or 16-bit single-channel image from the scene around them (the
/// mean of the nearest unmasked pixels), so that they hold no edge and no warm spot.
void fill_masked(cv::Mat& image, const cv::Mat& mask);

}  // namespace sar::flight
