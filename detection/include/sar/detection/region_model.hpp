// A learned check of thermal regions (8-bit input): is this warm region a person? The hand filters
// (thermal.hpp) cut by size, shape and isolation; on real footage people, bicycles, roof vents and
// warm patches of ground overlap in every one of those numbers, so a boosted classifier trained
// on labelled real imagery (HIT-UAV, `sar train thermal`; XGBoost) looks at the region's appearance on the
// ground: its thermal patch at a fixed metric scale and its radial profile, plus the numbers the
// filters already measured.
#pragma once

#include <sar/detection/thermal.hpp>
#include <sar/detection/view.hpp>

#include <opencv2/core.hpp>

#include <filesystem>
#include <memory>
#include <vector>

namespace sar::detection {

/// The features of the regions of one frame: one row of CV_32F each. A row depends only on the
/// image, the region and the view, so a model trained at one altitude and field of view applies
/// at others. The frame's running sums are made once, here: every patch of every region is read
/// from them (a real frame has hundreds of regions to score).
class RegionFeatures {
 public:
  /// @param image the 8-bit thermal frame the regions came from (kept by reference: cv::Mat)
  explicit RegionFeatures(const cv::Mat& image);
  /// @param frame what the thermal stage measured on the whole frame (seed threshold, statistics)
  [[nodiscard]] cv::Mat row(const ThermalRegion& region, const View& view, const ThermalResult& frame) const;

 private:
  cv::Mat image_, sums_;
};
/// One region's row (RegionFeatures of its frame made for it alone).
[[nodiscard]] cv::Mat region_features(const cv::Mat& image, const ThermalRegion& region, const View& view,
                                      const ThermalResult& frame);
/// Length of region_features' row.
[[nodiscard]] int region_feature_count();

/// A person can be two warm regions (head and body, body and a warm patch beside it): of two
/// scored regions of one frame closer than this on the ground, the weaker is the same body. On
/// held-out HIT-UAV flights dropping it lifted the recall at 3 false/img by 0.006 (0.3 m: 0.005,
/// 0.8 m: 0.002, 1 m: -0.009; docs/detection-config.md).
inline constexpr double kSameBodyRadius_m = 0.5;
/// Greedy non-maximum suppression over one frame's scored regions, strongest first: true for each
/// region within kSameBodyRadius_m of a stronger one that was itself kept (distances in pixels
/// times the two regions' mean ground sampling distance).
[[nodiscard]] std::vector<bool> beside_stronger(const std::vector<const ThermalRegion*>& regions,
                                                const std::vector<double>& scores);

/// Gradient-boosted trees (XGBoost), with the decision threshold chosen at training.
/// Immutable once trained or loaded: copies share the trees, and score() and scores() are const
/// and safe to call from many threads.
class RegionModel {
 public:
  struct TrainOptions {
    // The shipped model's settings (data/models/hit-uav-person.ubj; docs/detection-config.md).
    int trees = 600;  ///< boosting rounds, one tree each
    int max_depth = 6;
    double learning_rate = 0.1;  ///< each tree's share (XGBoost's eta)
    // Each tree sees a share of the rows and of the features (drawn from a fixed seed, so
    // training repeats exactly), and a leaf needs this much evidence: on held-out flights these
    // kept more persons at 3 false/img than every row and feature.
    double row_share = 0.8;      ///< XGBoost's subsample
    double feature_share = 0.5;  ///< XGBoost's colsample_bytree
    double min_leaf_weight = 2;  ///< XGBoost's min_child_weight (a sum of hessians)
    /// The threshold keeps this share of the training persons. Training persons score higher than
    /// unseen ones, the more so the deeper the trees: `sar train thermal` with folds replaces this
    /// threshold by one set on the folds' held-out scores (its --held-out-false-rate).
    double keep_person_fraction = 0.98;
  };
  /// @param features one row per region (region_features); @param person 1 = a person, 0 = not
  static RegionModel train(const cv::Mat& features, const std::vector<int>& person, const TrainOptions& options);
  /// Reads a model written by save() (XGBoost's own model file, .ubj); sar::InputError naming the
  /// file when it is missing, unreadable, damaged, or was trained on other features.
  static RegionModel load(const std::filesystem::path& file);
  void save(const std::filesystem::path& file) const;

  /// The boosted margin of one row (sar::InputError for any other count): higher is more person-like.
  [[nodiscard]] double score(const cv::Mat& features) const;
  /// The margins of many rows at once (one call into the trees, as a frame's regions are scored).
  [[nodiscard]] std::vector<double> scores(const cv::Mat& features) const;
  /// score() at or above this: a person. By night the ground is cool and a person stands out, so
  /// a lower threshold finds more of them for the false alarms a day threshold allows
  /// (ThermalConfig::night; docs/detection-config.md). The two may be equal.
  [[nodiscard]] double threshold(bool night) const { return night ? night_threshold_ : day_threshold_; }
  void set_thresholds(double day, double night) { day_threshold_ = day, night_threshold_ = night; }

 private:
  std::shared_ptr<void> booster_;  // XGBoost's BoosterHandle
  double day_threshold_ = 0, night_threshold_ = 0;
};

}  // namespace sar::detection
