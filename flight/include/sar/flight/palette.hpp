// False-colour thermal images (DJI's and FLIR's palettes) back to a monotone warmth image: the
// palette is a curve through colour space from cold to warm, and each pixel's warmth is its
// position along it. The curve is named, or recovered from the images themselves.
#pragma once

#include <opencv2/core.hpp>

#include <string>
#include <vector>

namespace sar::flight {

class Palette {
 public:
  /// @param bgr_cold_to_warm at least two colours; the curve runs through them in order
  explicit Palette(std::vector<cv::Vec3b> bgr_cold_to_warm);

  /// A built-in palette: ironbow, white_hot, black_hot, rainbow, arctic, lava (close to the
  /// cameras' own, which differ slightly between makers). sar::InputError names the choices.
  [[nodiscard]] static Palette named(const std::string& name);
  [[nodiscard]] static const std::vector<std::string>& names();

  /// The palette the images were rendered with. A palette image's colours lie along one curve;
  /// the curve is the longest path through the minimum spanning tree of the colours the images
  /// hold (5 bits per channel, rare colours such as JPEG's fringes left out), smoothed, with its
  /// darker end as the cold one (every built-in palette but black_hot). Pixels under
  /// `ignore` (non-zero, CV_8UC1, the images' size) are left out. sar::InputError when the
  /// images hold too few colours for a curve or their colours do not lie along one.
  [[nodiscard]] static Palette recover(const std::vector<cv::Mat>& bgr_images, const cv::Mat& ignore = {});

  /// The curve, resampled to 256 colours from cold to warm.
  [[nodiscard]] const std::vector<cv::Vec3b>& colours() const { return colours_; }
  /// 8-bit warmth (CV_8UC1): each pixel's position along the curve, 0 = coldest, 255 = warmest.
  [[nodiscard]] cv::Mat to_warmth(const cv::Mat& bgr) const;
  /// Each pixel's distance to the curve in 8-bit colour units (CV_8UC1, saturated at 255).
  [[nodiscard]] cv::Mat distance(const cv::Mat& bgr) const;
  /// Mean distance of the pixels to the curve (how well the images fit it).
  [[nodiscard]] double mean_distance(const cv::Mat& bgr) const;

 private:
  void build_lookup();
  std::vector<cv::Vec3b> colours_;
  std::vector<std::uint8_t> position_;  // 64^3 cells: warmth of the nearest curve point
  std::vector<std::uint8_t> distance_;  // 64^3 cells: distance to it
};

}  // namespace sar::flight
