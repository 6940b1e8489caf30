// Thermal candidates (the paper's steps 1-2): threshold for human temperature, connected regions,
// second-moment ellipses, and rejection by border contact, shape and METRIC size (from the ground
// sampling distance at the region, so the same filter works at 20 m and 120 m).
#pragma once

#include <sar/detection/parameters.hpp>
#include <sar/detection/view.hpp>

#include <opencv2/core.hpp>

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

namespace sar::detection {

class RegionModel;

/// How thermal pixels relate to temperature.
enum class ThermalEncoding {
  gray8,          ///< 8-bit non-radiometric, automatic gain: only relative thresholds work
  radiometric16,  ///< 16-bit counts with a configured linear mapping to degrees C
};

/// Thresholds of the thermal stage. Keys, units and ranges: thermal_parameters().
struct ThermalConfig {
  // Radiometric input: temperature_c = count * scale + offset, body band [min, max].
  double radiometric_scale_c_per_count = 0.01;
  double radiometric_offset_c = -273.15;
  double body_min_c = 24.0;
  double body_max_c = 40.0;
  // 8-bit input: warmer than the local background (a white top-hat over a window of ground size
  // background_window_m) by at least max(min_contrast_grey, mean + contrast_sigma * sigma) of that
  // residual over the whole frame (warm clutter in view raises it: docs/detection-config.md).
  double background_window_m = 2.5;
  double min_contrast_grey = 10.0;
  double contrast_sigma = 3.0;
  double thermal_only_contrast_sigma = 5.0;  ///< the seed contrast for evidence without a colour check
  double grow_fraction = 0.5;  ///< a region holds the pixels above this fraction of its peak contrast
  double max_grow_fraction = 0.0;  ///< each region is grown again up to this fraction: its core (0: off)
  // Shape and size.
  int min_area_px = 4;
  double min_axis_ratio = 0.15;  ///< minor / major axis of the fitted ellipse
  double min_area_m2 = 0.08;
  double max_area_m2 = 2.5;
  double min_major_m = 0.3;
  double max_major_m = 2.6;
  double max_minor_m = 1.3;
  // People lying head to foot are one warm strip too long for a body but as narrow as one: it may
  // be cut along its length into up to this many pieces, each a candidate. 1 (never cut) by
  // default: on a real still the cut made bodies of burned-in text (docs/detection-config.md).
  int max_bodies_in_line = 1;
  // A standing person seen obliquely covers height / tan(depression) more ground along the view;
  // the upper bounds on the major axis and area grow by that (0 = only lying bodies).
  double standing_height_m = 1.9;
  // Optics blur and halo widen every region by about this many pixels, whatever the range.
  double blur_px = 2.0;
  bool reject_border = true;
  double max_ring_warm_fraction = 0.15;
  double max_overlap_fraction = 0.5;
  double search_window_factor = 2.0;
  int max_regions = 400;  ///< strongest first; bounds the time of a cluttered frame
  // The operator knows whether the flight is by night; the region model has a threshold for each.
  bool night = false;
};

[[nodiscard]] const std::vector<Parameter<ThermalConfig>>& thermal_parameters();

/// Why a region did not become a candidate.
enum class RejectReason {
  none,  ///< kept
  too_small_px,
  border,     ///< touches the image border (may belong to a bigger warm object)
  elongated,  ///< minor/major below min_axis_ratio
  too_small_m,
  too_big_m,
  no_ground,        ///< its pixels do not meet the ground (sky), so no metric size
  not_isolated,     ///< warm surroundings: an edge of a warm roof or road, not a body on cooler ground
  not_person_like,  ///< passed the filters, but the region model scored it below its threshold
  same_body,        ///< the region model kept a stronger region within kSameBodyRadius_m (region_model.hpp)
};
[[nodiscard]] const char* to_string(RejectReason reason);

/// One warm region with its ellipse, in the thermal image and on the ground.
struct ThermalRegion {
  Eigen::Vector2d centre_px = Eigen::Vector2d::Zero();  ///< intensity-unweighted centroid
  double major_px = 0, minor_px = 0;  ///< full axis lengths of the second-moment ellipse (4 sqrt(lambda))
  double orientation_rad = 0;  ///< major axis angle from +u towards +v (image), in (-pi/2, pi/2]
  int area_px = 0;
  cv::Rect bbox_px;
  double peak_contrast = 0;  ///< grey levels above background (8-bit) or degrees C (radiometric)
  double gsd_m_per_px = 0;   ///< at the centre
  bool truncated = false;  ///< reaches the edge of its search window: part of something bigger
  /// The core of a warm region too big for a body (max_grow_fraction): a body only where the colour
  /// check says so, never by thermal evidence alone.
  bool core_of_bigger = false;
  double ring_warm_fraction = 0;  ///< share of a surrounding ring as warm as the region's edge (8-bit)
  double area_m2 = 0, major_m = 0, minor_m = 0;
  bool model_scored = false;  ///< a region model looked at it (it passed every filter first)
  double model_score = 0;     ///< that model's margin (region_model.hpp)
  RejectReason rejected = RejectReason::none;
};

/// Result of one thermal frame: every region found and whether it was kept.
struct ThermalResult {
  std::vector<ThermalRegion> regions;  ///< kept ones first, in no particular order otherwise
  int kept = 0;
  double threshold = 0;  ///< seed threshold used (grey levels or degrees C)
  /// 8-bit input without a region model: the least peak contrast of a region that counts as a body
  /// with no colour check (thermal_only_contrast_sigma); 0 otherwise.
  double thermal_only_threshold = 0;
  /// 8-bit input with a region model (or set_frame_statistics): the frame's grey level statistics
  /// (every 4th row); 0 otherwise.
  double frame_mean = 0, frame_sd = 0;
};

/// Thermal stage. Stateless apart from its configuration: thread-safe per instance.
class ThermalDetector {
 public:
  explicit ThermalDetector(ThermalConfig config, ThermalEncoding encoding);
  /// @param thermal CV_8UC1 (gray8) or CV_16UC1 (radiometric16); checked by the caller.
  /// @param view the thermal camera's geometry, for metric sizes.
  [[nodiscard]] ThermalResult detect(const cv::Mat& thermal, const View& view) const;
  [[nodiscard]] const ThermalConfig& config() const { return config_; }
  [[nodiscard]] ThermalEncoding encoding() const { return encoding_; }
  /// A learned person check run on the regions that pass the filters (8-bit input only; a
  /// radiometric detector refuses one). Shared: a model is immutable and thread-safe.
  void set_region_model(std::shared_ptr<const RegionModel> model);
  [[nodiscard]] const RegionModel* region_model() const { return model_.get(); }
  /// ThermalResult::frame_mean / frame_sd are computed for a region model; this asks for them
  /// without one too (training features).
  void set_frame_statistics(bool on) { frame_statistics_ = on; }

 private:
  std::vector<ThermalRegion> peak_regions_gray8(const cv::Mat& image, const View& view,
                                                ThermalResult& result) const;
  /// Sets region.rejected; returns the pieces a region too long for one body may be cut into (1: none).
  int classify_region(ThermalRegion& region, const cv::Size& image, const View& view) const;
  int background_window_px(const View& view) const;
  ThermalConfig config_;
  ThermalEncoding encoding_;
  std::shared_ptr<const RegionModel> model_;
  bool frame_statistics_ = false;
};

}  // namespace sar::detection
