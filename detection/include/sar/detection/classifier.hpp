// Colour classification (the paper's step 4): the Kruppa et al. body cascades on a small window of
// the colour image around the projected thermal candidate, sized from the body size expected at
// that range and rotated so the body's major axis is vertical. Restricting the cascades to the few
// scales geometry allows is where the speed comes from.
#pragma once

#include <sar/detection/parameters.hpp>

#include <opencv2/core.hpp>
#include <opencv2/objdetect.hpp>

#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <vector>

namespace sar::detection {

struct ClassifierConfig {
  double scale_factor = 1.1;  ///< between cascade scans (the paper's 1.2 missed half the frames)
  int min_neighbors = 0;      ///< any hit counts (the HOG check behind it rejects the weak ones)
  double body_to_native = 1.25;  ///< expected body length / cascade native height after resampling
  double scale_span = 1.6;    ///< largest / smallest scanned object size
  double window_width_share = 0.9;   ///< window width / expected body length (after resampling)
  double window_height_share = 1.4;  ///< window height / expected body length
  bool try_both_ends = true;  ///< the thermal ellipse cannot tell head from feet: scan upright and flipped
  bool stop_at_first_hit = true;  ///< the first cascade that fires decides (later ones are not run)
  bool use_fullbody = true;
  bool use_upperbody = true;
  bool use_lowerbody = true;
  /// The part cascades scan only their end of the upright window: the upper body the top rows,
  /// the lower body the bottom rows (the flipped pass brings the other end up). Half the positions,
  /// and no upper-body hit on a pair of legs.
  double upper_rows_share = 0.7;  ///< window rows, from the top, the upper-body cascade scans
  double lower_rows_share = 0.75;  ///< window rows, from the bottom, the lower-body cascade scans
  /// Unsharp mask on the resampled window before the cascades: a shutter's motion blur and the
  /// resampling soften the edges the Haar features measure (the cascades were trained on sharp
  /// pedestrians); 1 and 1 px keep 0.87 of bodies classified through 2 px of blur against 0.78.
  double sharpen_gain = 1.0;  ///< window + gain x (window - window blurred); 0 turns it off
  double sharpen_sigma_px = 1.0;  ///< the blur it subtracts, in resampled window pixels
  /// Beyond the paper: a window a cascade fired on must also look like a person to the
  /// Dalal-Triggs HOG people detector. The Haar cascades fire on any elongated blob of the right
  /// size about half the time (an animal lying in grass); HOG's gradient histograms do not.
  bool hog_verify = true;
  double hog_min_score = 1.4;  ///< least SVM margin of the best HOG window (the detector's own 0 is loose)
  double hog_body_px = 100.0;  ///< expected body length after resampling (a 64 x 128 window's pedestrian)
};

[[nodiscard]] const std::vector<Parameter<ClassifierConfig>>& classifier_parameters();

/// What the classifier saw in one window.
struct Classification {
  /// Which cascades fired. With stop_at_first_hit, the ones after the first hit were not run.
  bool fullbody = false, upperbody = false, lowerbody = false;
  bool ran = false;      ///< false when the window left the colour image
  int scans = 0;         ///< cascade scans run (detectMultiScale calls): 1 to 6, 6 when none fires
  bool hog_ran = false;  ///< the HOG check ran (a cascade fired and hog_verify is on)
  double hog_score = 0;  ///< its best SVM margin, when it ran (of the end the cascades fired on alone, when that passed)
  bool hog_rejected = false;  ///< a cascade fired but HOG said no person
  cv::Rect window_px;    ///< bounding box in the colour image of the sampled window
  [[nodiscard]] bool cascade_fired() const { return fullbody || upperbody || lowerbody; }
  [[nodiscard]] bool body() const { return cascade_fired() && !hog_rejected; }
};

/// The three cascades. Loading is slow; classify() is const and thread-safe only per instance
/// (OpenCV cascades keep scratch buffers), so give each thread its own classifier.
class BodyClassifier {
 public:
  /// Loads haarcascade_{fullbody,upperbody,lowerbody}.xml from `cascade_dir`; sar::InputError names
  /// the file that is missing or does not load.
  BodyClassifier(const std::filesystem::path& cascade_dir, ClassifierConfig config);

  /// Debian's opencv-data folder, or $SAR_CASCADE_DIR.
  [[nodiscard]] static std::filesystem::path default_cascade_dir();

  /// @param colour 8-bit BGR or grey colour frame
  /// @param centre_px body centre in the colour image
  /// @param body_length_px expected body length in colour pixels at that range
  /// @param axis_rad body axis angle in the colour image, from +u towards +v
  [[nodiscard]] Classification classify(const cv::Mat& colour, const Eigen::Vector2d& centre_px,
                                        double body_length_px, double axis_rad);

  /// The same window, upright, as the cascades see it (for tests and debugging).
  [[nodiscard]] cv::Mat upright_window(const cv::Mat& colour, const Eigen::Vector2d& centre_px, double body_length_px,
                                       double axis_rad, cv::Rect* footprint = nullptr) const;

  /// A full-frame scan with the full-body cascade over its whole scale range: what one would do
  /// without the thermal focus (the benchmark's reference).
  [[nodiscard]] std::vector<cv::Rect> full_frame_fullbody(const cv::Mat& colour);

 private:
  [[nodiscard]] double hog_score(const cv::Mat& colour, const Eigen::Vector2d& centre_px, double body_length_px,
                                 double axis_rad, bool flipped_first) const;
  ClassifierConfig config_;
  cv::CascadeClassifier full_, upper_, lower_;
  cv::HOGDescriptor hog_;
};

}  // namespace sar::detection
