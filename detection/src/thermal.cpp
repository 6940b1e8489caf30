// Thermal stage: warm regions -> ellipses -> shape and metric filters.
#include <sar/detection/region_model.hpp>
#include <sar/detection/thermal.hpp>
#include <sar/geo/error.hpp>

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <array>
#include <cmath>

namespace sar::detection {

const std::vector<Parameter<ThermalConfig>>& thermal_parameters() {
  using C = ThermalConfig;
  static const std::vector<Parameter<C>> table = {
      {"radiometric_scale_c_per_count", "degC/count", 1e-6, 10.0, "16-bit input: degrees C per count",
       &C::radiometric_scale_c_per_count},
      {"radiometric_offset_c", "degC", -500.0, 500.0, "16-bit input: degrees C at count 0",
       &C::radiometric_offset_c},
      {"body_min_c", "degC", -20.0, 60.0, "16-bit input: lowest apparent body temperature", &C::body_min_c},
      {"body_max_c", "degC", -20.0, 80.0, "16-bit input: highest apparent body temperature", &C::body_max_c},
      {"background_window_m", "m", 0.5, 50.0, "8-bit input: ground size of the local background window",
       &C::background_window_m},
      {"min_contrast_grey", "grey", 1.0, 255.0, "8-bit input: least seed contrast over the local background",
       &C::min_contrast_grey},
      {"contrast_sigma", "sigma", 0.0, 20.0,
       "8-bit input: seed contrast in standard deviations of the residual, above its mean",
       &C::contrast_sigma},
      {"thermal_only_contrast_sigma", "sigma", 0.0, 20.0,
       "8-bit input without a region model: in a frame with no colour check, a region counts as a body only "
       "if its peak is this many standard deviations of the residual above its mean",
       &C::thermal_only_contrast_sigma},
      {"grow_fraction", "1", 0.1, 1.0, "8-bit input: regions grow down to this fraction of the seed contrast",
       &C::grow_fraction},
      {"max_grow_fraction", "1", 0.0, 1.0,
       "8-bit input: each region is grown again at higher fractions of its seed contrast, up to this, and "
       "becomes its core, the highest still body-sized (a body on a warm, textured road; at or below "
       "grow_fraction, as 0: never)",
       &C::max_grow_fraction},
      {"min_area_px", "px", 1, 10000, "smallest region in pixels", nullptr, &C::min_area_px},
      {"min_axis_ratio", "1", 0.0, 1.0, "least minor/major axis ratio of the fitted ellipse",
       &C::min_axis_ratio},
      {"min_area_m2", "m2", 0.0, 100.0, "least ground area of a region", &C::min_area_m2},
      {"max_area_m2", "m2", 0.0, 1000.0, "largest ground area of a region", &C::max_area_m2},
      {"min_major_m", "m", 0.0, 10.0, "least major axis on the ground", &C::min_major_m},
      {"max_major_m", "m", 0.0, 50.0, "largest major axis on the ground", &C::max_major_m},
      {"max_minor_m", "m", 0.0, 50.0, "largest minor axis on the ground", &C::max_minor_m},
      {"max_bodies_in_line", "1", 1, 4,
       "a region too long for one body but as narrow as one is cut into up to this many candidates along its "
       "length (people lying head to foot; 1: never)",
       nullptr, &C::max_bodies_in_line},
      {"standing_height_m", "m", 0.0, 3.0, "standing body height for oblique views (0 = lying only)",
       &C::standing_height_m},
      {"blur_px", "px", 0.0, 10.0, "optics blur and halo added to each axis", &C::blur_px},
      {"max_ring_warm_fraction", "1", 0.0, 1.0,
       "8-bit input: most of the surrounding ring that may be as warm as the region",
       &C::max_ring_warm_fraction},
      {"max_overlap_fraction", "1", 0.0, 1.0,
       "8-bit input: a new region sharing more than this with found ones is the same body",
       &C::max_overlap_fraction},
      {"search_window_factor", "1", 0.5, 4.0,
       "8-bit input: a region may span this many background windows before it counts as part of something "
       "bigger",
       &C::search_window_factor},
      {"max_regions", "1", 1, 100000, "most regions examined per frame (strongest first)", nullptr,
       &C::max_regions},
      {"reject_border", "bool", 0, 1, "reject regions touching the image border", nullptr, nullptr,
       &C::reject_border},
      {"night", "bool", 0, 1,
       "8-bit input with a region model: the flight is at night, so the model's night threshold applies",
       nullptr, nullptr, &C::night},
  };
  return table;
}

const char* to_string(RejectReason reason) {
  switch (reason) {
    case RejectReason::none: return "kept";
    case RejectReason::too_small_px: return "too_small_px";
    case RejectReason::border: return "border";
    case RejectReason::elongated: return "elongated";
    case RejectReason::too_small_m: return "too_small_m";
    case RejectReason::too_big_m: return "too_big_m";
    case RejectReason::no_ground: return "no_ground";
    case RejectReason::not_isolated: return "not_isolated";
    case RejectReason::not_person_like: return "not_person_like";
    case RejectReason::same_body:
      return "same_body";
  }
  return "?";
}

ThermalDetector::ThermalDetector(ThermalConfig config, ThermalEncoding encoding)
    : config_(config), encoding_(encoding) {
  validate_parameters(thermal_parameters(), config_, "detection.thermal");
  // Each key within its range can still make a band no region fits: every person silently lost.
  auto ordered = [](double low, double high, const char* low_key, const char* high_key) {
    if (low > high)
      throw InputError(std::string("detection.thermal: ") + low_key + " " + std::to_string(low) +
                       " is above " + high_key + " " + std::to_string(high) + "; no region could pass");
  };
  ordered(config_.body_min_c, config_.body_max_c, "body_min_c", "body_max_c");
  ordered(config_.min_area_m2, config_.max_area_m2, "min_area_m2", "max_area_m2");
  ordered(config_.min_major_m, config_.max_major_m, "min_major_m", "max_major_m");
}

void ThermalDetector::set_region_model(std::shared_ptr<const RegionModel> model) {
  if (model && encoding_ != ThermalEncoding::gray8)
    throw InputError("detection.thermal: a region model needs 8-bit input (its features are relative grey levels)");
  model_ = std::move(model);
}

namespace {

// Smallest ground sampling distance over the image (where bodies look biggest), for window sizes.
double min_gsd_m_per_px(const View& view) {
  const double w = view.camera->width_px() - 1.0, h = view.camera->height_px() - 1.0;
  double best = std::numeric_limits<double>::infinity();
  for (const Eigen::Vector2d& p : {Eigen::Vector2d(w / 2, h / 2), Eigen::Vector2d(w / 2, h), Eigen::Vector2d(w / 2, 0),
                                  Eigen::Vector2d(0, h / 2), Eigen::Vector2d(w, h / 2)})
    if (const auto g = view.gsd_m_per_px(p)) best = std::min(best, *g);
  return best;
}

}  // namespace

namespace {

// Region statistics common to both encodings.
ThermalRegion region_from_mask(const cv::Mat& mask_roi, const cv::Rect& roi, double peak) {
  const cv::Moments mo = cv::moments(mask_roi, true);
  ThermalRegion r;
  r.area_px = static_cast<int>(std::lround(mo.m00));
  r.bbox_px = cv::boundingRect(mask_roi) + roi.tl();
  r.centre_px = {roi.x + mo.m10 / mo.m00, roi.y + mo.m01 / mo.m00};
  // Central second moments, plus a pixel's own variance (1/12) so one-pixel-wide regions have width.
  const double a = mo.mu20 / mo.m00 + 1.0 / 12, b = mo.mu11 / mo.m00, c = mo.mu02 / mo.m00 + 1.0 / 12;
  const double spread = std::sqrt(0.25 * (a - c) * (a - c) + b * b);
  r.major_px = 4.0 * std::sqrt(0.5 * (a + c) + spread);
  r.minor_px = 4.0 * std::sqrt(std::max(0.0, 0.5 * (a + c) - spread));
  r.orientation_rad = 0.5 * std::atan2(2 * b, a - c);
  r.peak_contrast = peak;
  return r;
}

}  // namespace

namespace {

// A region cut into `pieces` equal lengths of its major axis, each with the whole's width and warmth.
std::vector<ThermalRegion> cut_along_major(const ThermalRegion& whole, int pieces) {
  const Eigen::Vector2d along(std::cos(whole.orientation_rad), std::sin(whole.orientation_rad));
  const double length_px = whole.major_px / pieces;
  // Half the bounding box of each piece's ellipse.
  const double half_w = 0.5 * (std::abs(along.x()) * length_px + std::abs(along.y()) * whole.minor_px);
  const double half_h = 0.5 * (std::abs(along.y()) * length_px + std::abs(along.x()) * whole.minor_px);
  std::vector<ThermalRegion> out;
  for (int k = 0; k < pieces; ++k) {
    ThermalRegion piece = whole;
    piece.centre_px = whole.centre_px + (k - 0.5 * (pieces - 1)) * length_px * along;
    piece.major_px = length_px;
    piece.area_px = std::max(1, static_cast<int>(std::lround(double(whole.area_px) / pieces)));
    const cv::Rect box(cv::Point(static_cast<int>(std::floor(piece.centre_px.x() - half_w)),
                                 static_cast<int>(std::floor(piece.centre_px.y() - half_h))),
                       cv::Point(static_cast<int>(std::ceil(piece.centre_px.x() + half_w)) + 1,
                                 static_cast<int>(std::ceil(piece.centre_px.y() + half_h)) + 1));
    piece.bbox_px = box & whole.bbox_px;
    piece.rejected = RejectReason::none;
    // A skewed region (a body with a warm tail) can put an end piece's centre past its pixels.
    if (piece.bbox_px.empty() || !whole.bbox_px.contains(cv::Point(static_cast<int>(piece.centre_px.x()),
                                                                   static_cast<int>(piece.centre_px.y()))))
      continue;
    out.push_back(piece);
  }
  return out;
}

}  // namespace

int ThermalDetector::classify_region(ThermalRegion& r, const cv::Size& image, const View& view) const {
  const cv::Rect& box = r.bbox_px;
  const bool touches = box.x == 0 || box.y == 0 || box.x + box.width == image.width || box.y + box.height == image.height;
  const Eigen::Vector2d major_dir(std::cos(r.orientation_rad), std::sin(r.orientation_rad));
  const Eigen::Vector2d minor_dir(-major_dir.y(), major_dir.x());
  if (r.area_px < config_.min_area_px) {
    r.rejected = RejectReason::too_small_px;
    return 1;
  }
  if (config_.reject_border && touches) {
    r.rejected = RejectReason::border;
    return 1;
  }
  if (r.truncated) {
    r.rejected = RejectReason::too_big_m;
    return 1;
  }
  // (Bodies touching head to foot are this thin as a whole; deferring the check to cut them let
  // burned-in text strokes through as bodies, docs/detection-config.md.)
  if (r.minor_px / r.major_px < config_.min_axis_ratio) {
    r.rejected = RejectReason::elongated;
    return 1;
  }
  if (r.ring_warm_fraction > config_.max_ring_warm_fraction) {
    r.rejected = RejectReason::not_isolated;
    return 1;
  }
  const auto gsd = view.gsd_m_per_px(r.centre_px);
  const auto major = view.ground_distance_m(r.centre_px - 0.5 * r.major_px * major_dir,
                                            r.centre_px + 0.5 * r.major_px * major_dir);
  const auto minor = view.ground_distance_m(r.centre_px - 0.5 * r.minor_px * minor_dir,
                                            r.centre_px + 0.5 * r.minor_px * minor_dir);
  if (!gsd || !major || !minor) {
    r.rejected = RejectReason::no_ground;
    return 1;
  }
  r.gsd_m_per_px = *gsd;
  r.major_m = *major;
  r.minor_m = *minor;
  r.area_m2 = r.area_px * *gsd * *gsd;
  const double blur_m = config_.blur_px * *gsd;
  const double depression = std::asin(std::clamp(view.ray_down_component(r.centre_px), 1e-3, 1.0));
  const double standing_m = config_.standing_height_m / std::tan(depression);
  const double max_major_m = config_.max_major_m + standing_m + blur_m;
  const double max_minor_m = config_.max_minor_m + blur_m;
  const double max_area_m2 =
      config_.max_area_m2 * (max_major_m / config_.max_major_m) * (max_minor_m / std::max(config_.max_minor_m, 1e-9));
  if (r.area_m2 < config_.min_area_m2 || r.major_m < config_.min_major_m) {
    r.rejected = RejectReason::too_small_m;
  } else if (r.area_m2 > max_area_m2 || r.major_m > max_major_m || r.minor_m > max_minor_m) {
    r.rejected = RejectReason::too_big_m;
    // As narrow as a body but too long for one: two people lying head to foot, say. As wide as the
    // longest body's least width too, or a warm pipe would be cut into bodies.
    const int pieces = static_cast<int>(std::ceil(r.major_m / max_major_m));
    const bool body_wide = r.minor_m >= config_.min_axis_ratio * max_major_m && r.minor_m <= max_minor_m;
    if (body_wide && pieces <= config_.max_bodies_in_line && r.area_m2 <= pieces * max_area_m2 &&
        r.minor_px * pieces / r.major_px >= config_.min_axis_ratio)
      return pieces;
  }
  return 1;
}

std::vector<ThermalRegion> ThermalDetector::peak_regions_gray8(const cv::Mat& image, const View& view,
                                                               ThermalResult& result) const {
  cv::Mat residual;
  const int window_px = background_window_px(view);
  // The background is smooth at the window's scale: estimate it on a reduced image (a grey-scale
  // opening removes anything warm and smaller than the window), then bring it back to full size.
  const int factor = std::max(1, window_px / 12);
  cv::Mat small, background;
  if (factor > 1) {
    cv::resize(image, small, cv::Size(), 1.0 / factor, 1.0 / factor, cv::INTER_AREA);
  } else {
    small = image;
  }
  const int k = std::max(3, (window_px / factor) | 1);
  cv::morphologyEx(small, background, cv::MORPH_OPEN, cv::getStructuringElement(cv::MORPH_RECT, {k, k}));
  if (factor > 1) cv::resize(background, background, image.size(), 0, 0, cv::INTER_LINEAR);
  cv::subtract(image, background, residual);  // saturates at 0: only warmer than the background

  cv::Scalar mean, stddev;
  cv::meanStdDev(residual, mean, stddev);
  const double seed = std::max(config_.min_contrast_grey, mean[0] + config_.contrast_sigma * stddev[0]);
  result.threshold = seed;
  // Without a colour check a warm region is the only evidence: on a forest survey with no one in it
  // the seed contrast of 3 sigma confirmed 18 bodies of warm canopy, 5 sigma none.
  if (!model_)
    result.thermal_only_threshold =
        std::max(config_.min_contrast_grey, mean[0] + config_.thermal_only_contrast_sigma * stddev[0]);

  // Bodies are compact warm blobs. Seeds are the pixels above the seed contrast, strongest first;
  // each unclaimed one is the peak of a new region, so people standing close together (whose
  // bridge stays below the region level) stay apart.
  // Seeds come from the lightly smoothed residual so that single noisy pixels start nothing.
  // A smoothed pixel never exceeds the largest residual within the kernel's reach, and most of a
  // simulated frame holds no residual at the seed level: there only the bands of rows near one are
  // smoothed, each with the kernel's reach of rows around it, which gives those rows exactly what
  // smoothing the whole frame does. Cluttered real footage has seeds in most bands: there the
  // whole frame at once is cheaper. Seeds are listed band by band (findNonZero reads pixel by
  // pixel, countNonZero is vectorised).
  constexpr int kBandRows = 16, kReach = 2;  // 5 x 5 kernel
  const int bands = (residual.rows + kBandRows - 1) / kBandRows;
  auto rows_of = [&](int band) { return cv::Range(band * kBandRows, std::min(residual.rows, (band + 1) * kBandRows)); };
  auto wide_of = [&](const cv::Range& r) {
    return cv::Range(std::max(0, r.start - kReach), std::min(residual.rows, r.end + kReach));
  };
  cv::Mat above, smooth(residual.size(), CV_8U), strong, smoothed;
  cv::compare(residual, seed, above, cv::CMP_GE);
  std::vector<int> needed;
  for (int b = 0; b < bands; ++b)
    if (cv::countNonZero(above.rowRange(wide_of(rows_of(b)))) > 0) needed.push_back(b);
  const bool whole = 2 * needed.size() > static_cast<std::size_t>(bands);
  if (whole) cv::GaussianBlur(residual, smooth, {5, 5}, 1.0);
  std::vector<cv::Point> seeds, band_seeds;
  for (const int b : needed) {
    const cv::Range rows = rows_of(b), wide = wide_of(rows);
    cv::Mat band = smooth.rowRange(rows);
    if (!whole) {
      // Isolated: blurring a ROI of the frame without it rounds differently (by 1 grey) from the whole frame.
      cv::GaussianBlur(residual.rowRange(wide), smoothed, {5, 5}, 1.0, 1.0, cv::BORDER_DEFAULT | cv::BORDER_ISOLATED);
      smoothed.rowRange(rows.start - wide.start, rows.end - wide.start).copyTo(band);
    }
    cv::compare(band, seed, strong, cv::CMP_GE);
    if (cv::countNonZero(strong) == 0) continue;
    cv::findNonZero(strong, band_seeds);
    for (const cv::Point& p : band_seeds) seeds.emplace_back(p.x, p.y + rows.start);
  }
  // Strongest first, equals in reading order (the order they were listed in): a counting sort of
  // the 8-bit strengths (a comparison sort of a cluttered frame's seeds took 5 % of the stage).
  {
    std::array<std::size_t, 257> first{};
    for (const cv::Point& p : seeds) ++first[256 - smooth.at<uchar>(p)];
    for (std::size_t v = 1; v < first.size(); ++v) first[v] += first[v - 1];
    std::vector<cv::Point> by_strength(seeds.size());
    for (const cv::Point& p : seeds) by_strength[first[255 - smooth.at<uchar>(p)]++] = p;
    seeds.swap(by_strength);
  }

  // Each region: the pixels connected to the peak and warmer than grow_fraction of its contrast,
  // within a window a few body sizes wide (a warm road does not become one huge region).
  const int half = std::clamp(static_cast<int>(config_.search_window_factor * window_px / 2), 6, 80);
  const cv::Rect frame(0, 0, image.cols, image.rows);
  cv::Mat claimed = cv::Mat::zeros(image.size(), CV_8U);
  std::vector<ThermalRegion> regions;
  // The pixels connected to the peak at or above the level within the window: floodFill with a
  // fixed range. Everything after works on the box it filled, a body's few hundred pixels instead
  // of the window's ten thousand.
  auto grow = [&](const cv::Point& p, const cv::Rect& roi, double peak, double level, cv::Mat& region_mask) {
    cv::Mat local = residual(roi), mask = cv::Mat::zeros(roi.height + 2, roi.width + 2, CV_8U);
    cv::Rect filled;
    cv::floodFill(local, mask, p - roi.tl(), cv::Scalar(), &filled, cv::Scalar(peak - level), cv::Scalar(255),
                  4 | cv::FLOODFILL_MASK_ONLY | cv::FLOODFILL_FIXED_RANGE | (255 << 8));
    region_mask = mask(filled + cv::Point(1, 1));
    return filled + roi.tl();
  };
  auto describe = [&](const cv::Mat& region_mask, const cv::Rect& box, const cv::Rect& roi, double peak,
                      double level) {
    ThermalRegion r = region_from_mask(region_mask, box, peak);
    // Isolation: how much of a ring around the region is as warm as the region's own edge. A body
    // lies on cooler ground; edges of warm roofs and roads have warm neighbours.
    const int pad = std::max(2, static_cast<int>(0.5 * r.major_px));
    const cv::Rect outer = cv::Rect(r.bbox_px.x - pad, r.bbox_px.y - pad, r.bbox_px.width + 2 * pad,
                                    r.bbox_px.height + 2 * pad) &
                           frame;
    const cv::Rect inner =
        cv::Rect(r.bbox_px.x - 1, r.bbox_px.y - 1, r.bbox_px.width + 2, r.bbox_px.height + 2) & frame;
    cv::Mat ring_mask(outer.size(), CV_8U, cv::Scalar(255));
    ring_mask(inner - outer.tl()).setTo(0);
    cv::Mat warm;
    cv::compare(residual(outer), level, warm, cv::CMP_GE);
    cv::bitwise_and(warm, ring_mask, warm);
    const int ring_px = cv::countNonZero(ring_mask);
    r.ring_warm_fraction = ring_px ? double(cv::countNonZero(warm)) / ring_px : 0.0;
    // A region reaching its window's edge (where that edge is not the image border) goes on beyond
    // the window: a warm line or roof edge, bigger than any body.
    const cv::Rect& b = r.bbox_px;
    r.truncated = (b.x == roi.x && roi.x > 0) || (b.y == roi.y && roi.y > 0) ||
                  (b.x + b.width == roi.x + roi.width && roi.x + roi.width < image.cols) ||
                  (b.y + b.height == roi.y + roi.height && roi.y + roi.height < image.rows);
    return r;
  };
  for (const cv::Point& p : seeds) {
    if (claimed.at<uchar>(p)) continue;
    if (static_cast<int>(regions.size()) >= config_.max_regions) break;
    const cv::Rect roi = cv::Rect(p.x - half, p.y - half, 2 * half + 1, 2 * half + 1) & frame;
    const double peak = residual.at<uchar>(p);
    if (peak < 1.0) continue;  // a smoothed seed on a pixel with no contrast of its own
    const double level = std::max(1.0, std::ceil(peak * config_.grow_fraction));
    cv::Mat region_mask;
    const cv::Rect box = grow(p, roi, peak, level, region_mask);
    cv::Mat claimed_box = claimed(box), overlap;
    // A seed on the blurred rim of a body found already grows (at its lower level) a region that
    // mostly holds that body again: drop it. A neighbour's region overlaps only at the bridge.
    cv::bitwise_and(claimed_box, region_mask, overlap);
    const int region_px = cv::countNonZero(region_mask);
    claimed_box.setTo(255, region_mask);
    if (region_px == 0 || cv::countNonZero(overlap) > config_.max_overlap_fraction * region_px) continue;
    ThermalRegion r = describe(region_mask, box, roi, peak, level);
    // A body on warm, textured ground (a sunlit road) grows into the texture around it at the
    // low level: too big for a body, or body-sized with its centre pulled off the body, where the
    // colour check then looks. Grown again at higher levels, up to max_grow_fraction, the region
    // becomes its core: the highest that is still body-sized and passes what it passed. The whole
    // region stays claimed, so the texture starts no regions of its own.
    ThermalRegion judged = r;
    const bool regrows = config_.max_grow_fraction > config_.grow_fraction + 1e-9;
    const bool in_line =
        regrows && classify_region(judged, image.size(), view) > 1;  // head to foot: cut later
    const bool fits = judged.rejected == RejectReason::none;
    // (Not one reaching its window's edge: a warm line or roof edge, whatever its core.)
    if (regrows && !in_line && (fits || (judged.rejected == RejectReason::too_big_m && !r.truncated))) {
      constexpr double kGrowStep = 0.1;
      for (double f = config_.grow_fraction + kGrowStep; f <= config_.max_grow_fraction + 1e-9;
           f += kGrowStep) {
        const double higher = std::max(1.0, std::ceil(peak * f));
        if (higher >= peak) break;
        cv::Mat core_mask;
        const cv::Rect core_box = grow(p, roi, peak, higher, core_mask);
        ThermalRegion core = describe(core_mask, core_box, roi, peak, higher);
        judged = core;
        classify_region(judged, image.size(), view);
        if (judged.rejected == RejectReason::none) {
          r = core;
          r.core_of_bigger = !fits;
        } else if (fits || judged.rejected != RejectReason::too_big_m) {
          break;  // a core that no longer passes (too small, say): the last one that did stays
        }
      }
    }
    regions.push_back(r);
  }
  return regions;
}

int ThermalDetector::background_window_px(const View& view) const {
  const double gsd = min_gsd_m_per_px(view);
  const int window_px = std::isfinite(gsd) ? static_cast<int>(config_.background_window_m / gsd) : 25;
  return std::clamp(window_px, 7, 99);
}

ThermalResult ThermalDetector::detect(const cv::Mat& thermal, const View& view) const {
  ThermalResult result;
  if (encoding_ == ThermalEncoding::gray8) {
    result.regions = peak_regions_gray8(thermal, view, result);
    if (model_ || frame_statistics_) {
      // Every 4th row is plenty for two numbers, and a quarter of the cost.
      const cv::Mat rows(thermal.rows / 4, thermal.cols, CV_8UC1, const_cast<uchar*>(thermal.data), thermal.step * 4);
      cv::Scalar mean, sd;
      cv::meanStdDev(rows, mean, sd);
      result.frame_mean = mean[0];
      result.frame_sd = sd[0];
    }
  } else {
    const double lo = (config_.body_min_c - config_.radiometric_offset_c) / config_.radiometric_scale_c_per_count;
    const double hi = (config_.body_max_c - config_.radiometric_offset_c) / config_.radiometric_scale_c_per_count;
    cv::Mat mask, labels, stats, centroids;
    cv::inRange(thermal, cv::Scalar(std::ceil(lo)), cv::Scalar(std::floor(hi)), mask);
    result.threshold = config_.body_min_c;
    // BBDT: the default (Spaghetti) algorithm gives the same labels and statistics in five times
    // the time when asked for statistics (OpenCV 4.6).
    const int n = cv::connectedComponentsWithStats(mask, labels, stats, centroids, 8, CV_32S, cv::CCL_BBDT);
    for (int id = 1; id < n && static_cast<int>(result.regions.size()) < config_.max_regions; ++id) {
      if (stats.at<int>(id, cv::CC_STAT_AREA) < config_.min_area_px) continue;
      const cv::Rect box(stats.at<int>(id, cv::CC_STAT_LEFT), stats.at<int>(id, cv::CC_STAT_TOP),
                         stats.at<int>(id, cv::CC_STAT_WIDTH), stats.at<int>(id, cv::CC_STAT_HEIGHT));
      cv::Mat region_mask;
      cv::compare(labels(box), id, region_mask, cv::CMP_EQ);
      double max_count = 0;
      cv::minMaxLoc(thermal(box), nullptr, &max_count, nullptr, nullptr, region_mask);
      result.regions.push_back(region_from_mask(
          region_mask, box, max_count * config_.radiometric_scale_c_per_count + config_.radiometric_offset_c));
    }
  }
  // The model scores the regions the filters kept, all in one call.
  const std::size_t found = result.regions.size();
  for (std::size_t i = 0; i < found; ++i) {
    const int pieces = classify_region(result.regions[i], thermal.size(), view);
    if (pieces < 2) continue;
    for (ThermalRegion& piece : cut_along_major(result.regions[i], pieces)) {
      classify_region(piece, thermal.size(), view);
      result.regions.push_back(std::move(piece));
    }
  }
  std::vector<ThermalRegion*> to_score;
  for (ThermalRegion& r : result.regions)
    if (model_ && r.rejected == RejectReason::none) to_score.push_back(&r);
  cv::Mat features;
  if (!to_score.empty()) {
    const RegionFeatures features_of(thermal);
    features.reserve(to_score.size());
    for (const ThermalRegion* r : to_score) features.push_back(features_of.row(*r, view, result));
  }
  if (!to_score.empty()) {
    const std::vector<double> scores = model_->scores(features);
    const std::vector<bool> second = beside_stronger({to_score.begin(), to_score.end()}, scores);
    for (std::size_t i = 0; i < to_score.size(); ++i) {
      ThermalRegion& r = *to_score[i];
      r.model_scored = true;
      r.model_score = scores[i];
      if (r.model_score < model_->threshold(config_.night))
        r.rejected = RejectReason::not_person_like;
      else if (second[i])
        r.rejected = RejectReason::same_body;
    }
  }
  std::stable_partition(result.regions.begin(), result.regions.end(),
                        [](const ThermalRegion& r) { return r.rejected == RejectReason::none; });
  result.kept = static_cast<int>(std::count_if(result.regions.begin(), result.regions.end(),
                                               [](const ThermalRegion& r) { return r.rejected == RejectReason::none; }));
  return result;
}

}  // namespace sar::detection
