// Features of a thermal region and the boosted person check over them.
#include <sar/detection/region_model.hpp>
#include <sar/geo/error.hpp>

#include <opencv2/imgproc.hpp>
#include <opencv2/ml.hpp>

#include <algorithm>
#include <cmath>

namespace sar::detection {
namespace {

// Two patches centred on the region at fixed ground sizes: the wide one holds the surroundings
// (a bicycle's frame, a car's outline, a road edge), the narrow one the body itself.
constexpr double kWideSideM = 4.0, kNarrowSideM = 1.6;
constexpr int kWidePx = 8, kNarrowPx = 6;
constexpr int kScalarCount = 18;
// A region's distance from the frame's edge tells up to here (a region this far in is whole).
constexpr int kEdgeReachPx = 32;
// The radial profile: rings around the region's centre, by outer radius on the ground, sampled
// from a patch 2 x the last radius on a side at kProfilePx (0.2 m cells).
constexpr double kRingOuterM[] = {0.2, 0.4, 0.6, 0.9, 1.3, 2.0, 3.0, 4.0};
constexpr int kRingCount = 8, kProfilePx = 40;
// Per ring its mean and spread, the outer rings' maxima over the centre's, three contrasts.
constexpr int kProfileCount = 2 * kRingCount + (kRingCount - 1) + 3;

// The ground around the region, side_m on a side, as out_px x out_px floats, as the camera saw it.
// (Turning it so the major axis is vertical made the held-out figures slightly worse.)
cv::Mat ground_patch(const cv::Mat& image, const ThermalRegion& r, double side_m, int out_px) {
  const double side_px = std::max(2.0, side_m / std::max(r.gsd_m_per_px, 1e-3));
  const int n = static_cast<int>(std::ceil(std::min(side_px, 400.0)));
  cv::Mat patch, small;
  cv::getRectSubPix(image, cv::Size(n, n), cv::Point2f(static_cast<float>(r.centre_px.x()), static_cast<float>(r.centre_px.y())),
                    patch, CV_32F);
  cv::resize(patch, small, cv::Size(out_px, out_px), 0, 0, n > out_px ? cv::INTER_AREA : cv::INTER_LINEAR);
  return small;
}

// The patch in units of the region's own contrast over the patch's background (its border's
// median), so automatic gain and day or night do not change it.
void append_patch(const cv::Mat& small, double background, double contrast, float*& out) {
  for (int y = 0; y < small.rows; ++y)
    for (int x = 0; x < small.cols; ++x)
      *out++ = static_cast<float>(std::clamp((small.at<float>(y, x) - background) / contrast, -2.0, 3.0));
}

double border_median(const cv::Mat& small) {
  const int n = small.rows;
  std::vector<float> ring;
  for (int i = 0; i < n; ++i) {
    ring.push_back(small.at<float>(0, i));
    ring.push_back(small.at<float>(n - 1, i));
    if (i > 0 && i < n - 1) {
      ring.push_back(small.at<float>(i, 0));
      ring.push_back(small.at<float>(i, n - 1));
    }
  }
  std::nth_element(ring.begin(), ring.begin() + ring.size() / 2, ring.end());
  return ring[ring.size() / 2];
}

// The ring of each cell of the profile's patch (-1: a corner, in no ring). The patch always spans
// the same ground in the same cells, so this is one table (a hypot per cell per region was the
// largest single cost of the thermal stage with a model, under perf).
const std::vector<signed char>& profile_rings() {
  static const std::vector<signed char> table = [] {
    std::vector<signed char> ring(kProfilePx * kProfilePx, -1);
    const double cell_m = 2.0 * kRingOuterM[kRingCount - 1] / kProfilePx, centre = 0.5 * (kProfilePx - 1);
    for (int y = 0; y < kProfilePx; ++y)
      for (int x = 0; x < kProfilePx; ++x) {
        const double radius_m = std::hypot(x - centre, y - centre) * cell_m;
        if (radius_m > kRingOuterM[kRingCount - 1]) continue;
        int k = 0;
        while (k < kRingCount - 1 && radius_m >= kRingOuterM[k]) ++k;
        ring[y * kProfilePx + x] = static_cast<signed char>(k);
      }
    return ring;
  }();
  return table;
}

// Shallow boosted trees add up what single features say; whether the region is the hottest thing
// around it, and how fast it cools outwards, are differences of features, so they are spelled out:
// on held-out HIT-UAV flights this cut the false candidates at a higher recall by about 30 %
// (docs/detection-config.md).
void append_profile(const cv::Mat& image, const ThermalRegion& r, double background, double contrast, float*& out) {
  const double side_m = 2.0 * kRingOuterM[kRingCount - 1];
  const cv::Mat patch = ground_patch(image, r, side_m, kProfilePx);
  double sum[kRingCount] = {}, sum_sq[kRingCount] = {}, n[kRingCount] = {}, top[kRingCount];
  std::fill(std::begin(top), std::end(top), -2.0);  // the clamp's floor: below any sample
  const std::vector<signed char>& rings = profile_rings();
  for (int y = 0; y < kProfilePx; ++y)
    for (int x = 0; x < kProfilePx; ++x) {
      const int k = rings[y * kProfilePx + x];
      if (k < 0) continue;  // the corners: not a ring
      const double v = std::clamp((patch.at<float>(y, x) - background) / contrast, -2.0, 3.0);
      sum[k] += v, sum_sq[k] += v * v, n[k] += 1, top[k] = std::max(top[k], v);
    }
  double mean[kRingCount], outer_top = -2.0;
  for (int k = 0; k < kRingCount; ++k) {
    mean[k] = n[k] > 0 ? sum[k] / n[k] : 0.0;
    if (k > 0) outer_top = std::max(outer_top, top[k]);
  }
  for (int k = 0; k < kRingCount; ++k) *out++ = static_cast<float>(mean[k]);
  for (int k = 0; k < kRingCount; ++k)
    *out++ = static_cast<float>(n[k] > 1 ? std::sqrt(std::max(0.0, sum_sq[k] / n[k] - mean[k] * mean[k])) : 0.0);
  for (int k = 1; k < kRingCount; ++k) *out++ = static_cast<float>(top[k] - top[0]);
  *out++ = static_cast<float>(mean[0] - mean[1]);
  *out++ = static_cast<float>(mean[0] - mean[2]);
  *out++ = static_cast<float>(top[0] - outer_top);
}

}  // namespace

int region_feature_count() { return kScalarCount + kWidePx * kWidePx + kNarrowPx * kNarrowPx + kProfileCount; }

cv::Mat region_features(const cv::Mat& image, const ThermalRegion& r, const View& view, const ThermalResult& frame) {
  cv::Mat row(1, region_feature_count(), CV_32F);
  float* out = row.ptr<float>();
  const double depression_deg =
      std::asin(std::clamp(view.ray_down_component(r.centre_px), -1.0, 1.0)) * 180.0 / M_PI;
  const cv::Mat wide = ground_patch(image, r, kWideSideM, kWidePx);
  const double background = border_median(wide);
  const double contrast = std::max(r.peak_contrast, 1.0);
  const double seed_contrast = frame.threshold;
  const double ellipse_px = M_PI / 4.0 * r.major_px * r.minor_px;
  const double fill = ellipse_px > 0 ? r.area_px / ellipse_px : 0.0;
  // A region at the frame's edge may be a person cut in half (a single image has no later frame
  // that sees them whole) or the visible end of something bigger: the model weighs it.
  const cv::Rect& box = r.bbox_px;
  const int edge_px = std::min({box.x, box.y, image.cols - box.x - box.width, image.rows - box.y - box.height});
  const double scalars[kScalarCount] = {std::log(std::max(r.area_m2, 1e-3)),
                                        r.major_m,
                                        r.minor_m,
                                        r.major_px > 0 ? r.minor_px / r.major_px : 0.0,
                                        std::log(std::max(r.area_px, 1)),
                                        r.peak_contrast / std::max(seed_contrast, 1.0),
                                        r.peak_contrast,
                                        r.ring_warm_fraction,
                                        r.truncated ? 1.0 : 0.0,
                                        r.gsd_m_per_px,
                                        depression_deg,
                                        // The frame as a whole: day or night, clutter, gain.
                                        frame.frame_mean,
                                        frame.frame_sd,
                                        seed_contrast,
                                        (background - frame.frame_mean) / std::max(frame.frame_sd, 1.0),
                                        // How much of its ellipse the region fills (a blob, or a ring or a line).
                                        fill,
                                        edge_px <= 0 ? 1.0 : 0.0,
                                        std::clamp(edge_px, 0, kEdgeReachPx) * r.gsd_m_per_px};
  for (const double s : scalars) *out++ = static_cast<float>(s);
  append_patch(wide, background, contrast, out);
  append_patch(ground_patch(image, r, kNarrowSideM, kNarrowPx), background, contrast, out);
  append_profile(image, r, background, contrast, out);
  return row;
}

RegionModel RegionModel::train(const cv::Mat& features, const std::vector<int>& person, const TrainOptions& options) {
  if (features.rows != static_cast<int>(person.size()) || features.cols != region_feature_count() ||
      features.type() != CV_32F)
    throw InputError("region model: features and labels do not match");
  const auto positives = std::count(person.begin(), person.end(), 1);
  if (positives == 0 || positives == static_cast<long>(person.size()))
    throw InputError("region model: training needs both persons and non-persons");
  RegionModel m;
  m.boost_ = cv::ml::Boost::create();
  m.boost_->setBoostType(cv::ml::Boost::GENTLE);
  m.boost_->setWeakCount(options.weak_count);
  m.boost_->setMaxDepth(options.max_depth);
  m.boost_->setWeightTrimRate(0.0);  // trimming skips samples, and the rare persons are what matters
  m.boost_->setUseSurrogates(false);
  cv::Mat labels(static_cast<int>(person.size()), 1, CV_32S);
  for (std::size_t i = 0; i < person.size(); ++i) labels.at<int>(static_cast<int>(i)) = person[i] ? 1 : 0;
  m.boost_->train(cv::ml::TrainData::create(features, cv::ml::ROW_SAMPLE, labels));
  // The threshold: the score below which only (1 - keep) of the training persons fall.
  std::vector<double> scores;
  for (int i = 0; i < features.rows; ++i)
    if (person[static_cast<std::size_t>(i)]) scores.push_back(m.score(features.row(i)));
  std::sort(scores.begin(), scores.end());
  const auto k = static_cast<std::size_t>((1.0 - options.keep_person_fraction) * static_cast<double>(scores.size()));
  m.day_threshold_ = m.night_threshold_ = scores[std::min(k, scores.size() - 1)];
  return m;
}

double RegionModel::score(const cv::Mat& features) const {
  // PREDICT_SUM with RAW_OUTPUT: the sum of the trees' responses, a margin (positive = person);
  // either flag alone returns a 0/1 label.
  return boost_->predict(features, cv::noArray(), static_cast<int>(cv::ml::DTrees::PREDICT_SUM) | static_cast<int>(cv::ml::StatModel::RAW_OUTPUT));
}

void RegionModel::save(const std::filesystem::path& file) const {
  cv::FileStorage fs(file.string(), cv::FileStorage::WRITE);
  if (!fs.isOpened()) throw InputError(file.string() + ": cannot write the region model");
  fs << "sar_region_model" << "{";
  fs << "feature_count" << region_feature_count();
  fs << "threshold" << day_threshold_;
  fs << "threshold_night" << night_threshold_;
  fs << "boost" << "{";
  boost_->write(fs);
  fs << "}" << "}";
}

RegionModel RegionModel::load(const std::filesystem::path& file) {
  if (!std::filesystem::exists(file)) throw InputError(file.string() + ": region model not found");
  cv::FileStorage fs;
  try {
    fs.open(file.string(), cv::FileStorage::READ);
  } catch (const cv::Exception& e) {
    throw InputError(file.string() + ": not an OpenCV FileStorage file (" + e.msg + ")");
  }
  if (!fs.isOpened()) throw InputError(file.string() + ": cannot read the region model");
  const cv::FileNode root = fs["sar_region_model"];
  if (root.empty()) throw InputError(file.string() + ": no sar_region_model in it");
  if (static_cast<int>(root["feature_count"]) != region_feature_count())
    throw InputError(file.string() + ": trained on " + std::to_string(static_cast<int>(root["feature_count"])) +
                     " features, this build computes " + std::to_string(region_feature_count()));
  RegionModel m;
  if (root["threshold"].empty()) throw InputError(file.string() + ": no threshold in it");
  m.day_threshold_ = static_cast<double>(root["threshold"]);
  // Files written before there was a night threshold: the one threshold serves both.
  m.night_threshold_ = root["threshold_night"].empty() ? m.day_threshold_ : static_cast<double>(root["threshold_night"]);
  m.boost_ = cv::ml::Boost::create();
  try {
    m.boost_->read(root["boost"]);
  } catch (const cv::Exception& e) {
    throw InputError(file.string() + ": boost: " + e.msg);
  }
  if (!m.boost_->isTrained()) throw InputError(file.string() + ": boost: no trained trees");
  return m;
}

}  // namespace sar::detection
