// Features of a thermal region and the boosted person check over them (XGBoost's C API).
#include <sar/detection/region_model.hpp>
#include <sar/geo/error.hpp>

#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <xgboost/c_api.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <mutex>
#include <stdexcept>
#include <string>

namespace sar::detection {
namespace {

// Two patches centred on the region at fixed ground sizes: the wide one holds the surroundings
// (a bicycle's frame, a car's outline, a road edge), the narrow one the body itself.
constexpr double kWideSideM = 4.0, kNarrowSideM = 1.6;
constexpr int kWidePx = 8, kNarrowPx = 6;
// Two closer looks at the body: the ground 2.4 m on a side in 0.2 m cells (a person from above
// is a few cells of the narrow patch), and the 9 x 9 pixels round the centre as recorded.
constexpr double kFineSideM = 2.4;
constexpr int kFinePx = 12, kPixelPatchPx = 9;
constexpr int kScalarCount = 18;
// A region's distance from the frame's edge tells up to here (a region this far in is whole).
constexpr int kEdgeReachPx = 32;
// The radial profile: rings around the region's centre, by outer radius on the ground, sampled
// from a patch 2 x the last radius on a side at kProfilePx (0.2 m cells).
constexpr double kRingOuterM[] = {0.2, 0.4, 0.6, 0.9, 1.3, 2.0, 3.0, 4.0};
constexpr int kRingCount = 8, kProfilePx = 40;
// Per ring its mean and spread, the outer rings' maxima over the centre's, three contrasts.
constexpr int kProfileCount = 2 * kRingCount + (kRingCount - 1) + 3;

cv::Point2f centre_of(const ThermalRegion& r) {
  return {static_cast<float>(r.centre_px.x()), static_cast<float>(r.centre_px.y())};
}

// The integral over [0, x) x [0, y) of the frame as a function constant on each pixel (x, y in
// pixel edges: pixel (r, c) spans [c, c + 1) x [r, r + 1)), from its running sums: bilinear
// between the sums at the pixel's corners, exactly. Beyond the frame the edge pixels go on
// (what getRectSubPix's replicated border gave before).
double integral_at(const cv::Mat& image, const cv::Mat& sums, double x, double y) {
  const int w = image.cols, h = image.rows;
  auto inside = [&](double cx, double cy) {
    const int c = std::min(static_cast<int>(cx), w - 1), r = std::min(static_cast<int>(cy), h - 1);
    const double fx = cx - c, fy = cy - r;
    const double* top = sums.ptr<double>(r);
    const double* bottom = sums.ptr<double>(r + 1);
    return (1 - fy) * ((1 - fx) * top[c] + fx * top[c + 1]) +
           fy * ((1 - fx) * bottom[c] + fx * bottom[c + 1]);
  };
  const double cx = std::clamp(x, 0.0, static_cast<double>(w)),
               cy = std::clamp(y, 0.0, static_cast<double>(h));
  double g = inside(cx, cy);
  const double dx = x - cx, dy = y - cy;
  if (dx == 0 && dy == 0) return g;
  const int edge_c = x < 0 ? 0 : w - 1, edge_r = y < 0 ? 0 : h - 1;
  if (dx != 0) g += dx * (inside(edge_c + 1, cy) - inside(edge_c, cy));  // the edge column's sum up to cy
  if (dy != 0) g += dy * (inside(cx, edge_r + 1) - inside(cx, edge_r));  // the edge row's up to cx
  if (dx != 0 && dy != 0) g += dx * dy * image.at<uchar>(edge_r, edge_c);
  return g;
}

// integral_at over the grid xs x ys (row-major, ys outer), the same numbers: when the grid lies in
// the frame, each column's and row's pixel and fraction are found once, not per point (this was a
// fifth of the thermal stage's time with a model, under perf).
void grid_integrals(const cv::Mat& image, const cv::Mat& sums, const std::vector<double>& xs,
                    const std::vector<double>& ys, std::vector<double>& out) {
  const int w = image.cols, h = image.rows;
  out.resize(xs.size() * ys.size());
  const auto [x_lo, x_hi] = std::minmax_element(xs.begin(), xs.end());
  const auto [y_lo, y_hi] = std::minmax_element(ys.begin(), ys.end());
  if (!(*x_lo >= 0 && *x_hi <= w && *y_lo >= 0 && *y_hi <= h)) {
    for (std::size_t l = 0; l < ys.size(); ++l)
      for (std::size_t k = 0; k < xs.size(); ++k)
        out[l * xs.size() + k] = integral_at(image, sums, xs[k], ys[l]);
    return;
  }
  thread_local std::vector<int> column;
  thread_local std::vector<double> fx;
  column.resize(xs.size()), fx.resize(xs.size());
  for (std::size_t k = 0; k < xs.size(); ++k) {
    column[k] = std::min(static_cast<int>(xs[k]), w - 1);
    fx[k] = xs[k] - column[k];
  }
  for (std::size_t l = 0; l < ys.size(); ++l) {
    const int r = std::min(static_cast<int>(ys[l]), h - 1);
    const double fy = ys[l] - r;
    const double* top = sums.ptr<double>(r);
    const double* bottom = sums.ptr<double>(r + 1);
    double* row = &out[l * xs.size()];
    for (std::size_t k = 0; k < xs.size(); ++k) {
      const int c = column[k];
      row[k] = (1 - fy) * ((1 - fx[k]) * top[c] + fx[k] * top[c + 1]) +
               fy * ((1 - fx[k]) * bottom[c] + fx[k] * bottom[c + 1]);
    }
  }
}

// The ground around the region, side_m on a side, as out_px x out_px floats: each cell the mean
// of the pixels under it, read from the frame's running sums (the cost is the cells', not the
// pixels': hundreds of regions per real frame). A cell smaller than a pixel is the mean over a
// pixel-sized box at its centre, which is the bilinear interpolation there: never blockier than
// the pixels. (Turning the patch so the major axis is vertical made the held-out figures slightly
// worse: it is as the camera saw it.)
cv::Mat ground_patch(const cv::Mat& image, const cv::Mat& sums, const ThermalRegion& r, double side_m,
                     int out_px) {
  // A GSD that is not a number gives the largest side, not an undefined cast further down.
  const double gsd_m_per_px = r.gsd_m_per_px > 1e-3 ? r.gsd_m_per_px : 1e-3;
  const double side_px = std::clamp(side_m / gsd_m_per_px, 2.0, 400.0);
  const double cell_px = side_px / out_px, box_px = std::max(cell_px, 1.0);
  // Pixel centres are at integer coordinates, pixel edges at half-integers: +0.5 to edge coordinates.
  const double first_centre_x = r.centre_px.x() + 0.5 - 0.5 * side_px + 0.5 * cell_px;
  const double first_centre_y = r.centre_px.y() + 0.5 - 0.5 * side_px + 0.5 * cell_px;
  cv::Mat patch(out_px, out_px, CV_32F);
  const double box_area = box_px * box_px;
  thread_local std::vector<double> xs, ys, corner;
  if (box_px == cell_px) {  // the cells tile the patch: each corner is shared by four cells
    const int n = out_px + 1;
    const double x0 = first_centre_x - 0.5 * cell_px, y0 = first_centre_y - 0.5 * cell_px;
    xs.resize(n), ys.resize(n);
    for (int k = 0; k < n; ++k) xs[k] = x0 + k * cell_px, ys[k] = y0 + k * cell_px;
    grid_integrals(image, sums, xs, ys, corner);
    for (int l = 0; l < out_px; ++l)
      for (int k = 0; k < out_px; ++k) {
        const double* a = &corner[l * n + k];
        patch.at<float>(l, k) = static_cast<float>((a[n + 1] - a[n] - a[1] + a[0]) / box_area);
      }
    return patch;
  }
  // Cells smaller than a pixel: each a box of its own, its corners on two interleaved grids (the
  // box's low and high edges), as one grid of 2 x out_px coordinates a side.
  const int n = 2 * out_px;
  xs.resize(n), ys.resize(n);
  for (int k = 0; k < out_px; ++k) {
    const double x = first_centre_x + k * cell_px - 0.5 * box_px,
                 y = first_centre_y + k * cell_px - 0.5 * box_px;
    xs[2 * k] = x, xs[2 * k + 1] = x + box_px, ys[2 * k] = y, ys[2 * k + 1] = y + box_px;
  }
  grid_integrals(image, sums, xs, ys, corner);
  for (int l = 0; l < out_px; ++l)
    for (int k = 0; k < out_px; ++k) {
      const double* low = &corner[(2 * l) * n + 2 * k];       // y
      const double* high = &corner[(2 * l + 1) * n + 2 * k];  // y + box
      const double sum = high[1] - high[0] - low[1] + low[0];
      patch.at<float>(l, k) = static_cast<float>(sum / box_area);
    }
  return patch;
}

// The n x n pixels round the region's centre, as floats, not resampled.
cv::Mat pixel_patch(const cv::Mat& image, const ThermalRegion& r, int n) {
  cv::Mat patch;
  cv::getRectSubPix(image, cv::Size(n, n), centre_of(r), patch, CV_32F);
  return patch;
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
void append_profile(const cv::Mat& image, const cv::Mat& sums, const ThermalRegion& r, double background,
                    double contrast, float*& out) {
  const double side_m = 2.0 * kRingOuterM[kRingCount - 1];
  const cv::Mat patch = ground_patch(image, sums, r, side_m, kProfilePx);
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

int region_feature_count() {
  return kScalarCount + kWidePx * kWidePx + kNarrowPx * kNarrowPx + kFinePx * kFinePx +
         kPixelPatchPx * kPixelPatchPx + kProfileCount;
}

RegionFeatures::RegionFeatures(const cv::Mat& image) : image_(image) {
  if (image.type() != CV_8UC1 || image.empty())
    throw InputError("region features: the frame is not 8-bit, one channel");
  cv::integral(image, sums_, CV_64F);
}

cv::Mat region_features(const cv::Mat& image, const ThermalRegion& r, const View& view, const ThermalResult& frame) {
  return RegionFeatures(image).row(r, view, frame);
}

cv::Mat RegionFeatures::row(const ThermalRegion& r, const View& view, const ThermalResult& frame) const {
  if (!r.centre_px.allFinite()) throw InputError("region features: the region's centre is not a number");
  const cv::Mat& image = image_;
  cv::Mat row(1, region_feature_count(), CV_32F);
  float* out = row.ptr<float>();
  const double depression_deg =
      std::asin(std::clamp(view.ray_down_component(r.centre_px), -1.0, 1.0)) * 180.0 / M_PI;
  const cv::Mat wide = ground_patch(image, sums_, r, kWideSideM, kWidePx);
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
  append_patch(ground_patch(image, sums_, r, kNarrowSideM, kNarrowPx), background, contrast, out);
  append_patch(ground_patch(image, sums_, r, kFineSideM, kFinePx), background, contrast, out);
  append_patch(pixel_patch(image, r, kPixelPatchPx), background, contrast, out);
  append_profile(image, sums_, r, background, contrast, out);  // last: the tests find it at the row's end
  return row;
}

std::vector<bool> beside_stronger(const std::vector<const ThermalRegion*>& regions,
                                  const std::vector<double>& scores) {
  if (regions.size() != scores.size()) throw std::logic_error("beside_stronger: one score per region");
  std::vector<std::size_t> order(regions.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return scores[a] > scores[b]; });
  std::vector<bool> second(regions.size(), false);
  std::vector<std::size_t> kept;
  for (const std::size_t i : order) {
    const ThermalRegion& r = *regions[i];
    second[i] = std::any_of(kept.begin(), kept.end(), [&](std::size_t k) {
      const ThermalRegion& s = *regions[k];
      const double gsd_m_per_px = 0.5 * (r.gsd_m_per_px + s.gsd_m_per_px);
      return (r.centre_px - s.centre_px).norm() * gsd_m_per_px < kSameBodyRadius_m;
    });
    if (!second[i]) kept.push_back(i);
  }
  return second;
}

namespace {

// XGBoost reports a failure as a non-zero return and a thread-local message.
void check(int rc, const std::string& what) {
  if (rc != 0) throw InputError(what + ": " + XGBGetLastError());
}

// One booster handle, freed with the last model sharing it.
std::shared_ptr<void> new_booster(DMatrixHandle* train, bst_ulong count) {
  static std::once_flag quiet;
  std::call_once(quiet, [] { check(XGBSetGlobalConfig(R"({"verbosity": 0})"), "region model: XGBoost"); });
  BoosterHandle handle = nullptr;
  check(XGBoosterCreate(train, count, &handle), "region model");
  return {handle, [](void* h) { XGBoosterFree(h); }};
}

// A number as text that reads back to the same double (17 digits; the project never leaves the
// C locale, so the point is a point).
std::string exact(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%.17g", value);
  return text;
}

// A booster's parameter (XGBoosterSetParam) or string attribute (XGBoosterSetAttr).
void set(void* booster, int (*setter)(BoosterHandle, const char*, const char*), const char* key,
         const std::string& value) {
  check(setter(booster, key, value.c_str()), std::string("region model: ") + key);
}

// One thread per booster: training is then the same whatever the machine's cores (a histogram
// summed by several threads rounds differently), and the detector's own threads are not
// oversubscribed.
void single_threaded(void* booster) { set(booster, XGBoosterSetParam, "nthread", "1"); }

std::vector<std::uint8_t> model_bytes(void* booster, const char* format, const std::string& where) {
  bst_ulong length = 0;
  const char* bytes = nullptr;
  const std::string config = std::string(R"({"format": ")") + format + "\"}";
  check(XGBoosterSaveModelToBuffer(booster, config.c_str(), &length, &bytes), where);
  return {bytes, bytes + length};
}

// A model file holds its own checksum (FNV-1a, 64 bits, 16 hex digits) over everything else in
// it, read as JSON: a changed split value would pass every structural check and score every
// region plausibly and wrongly.
constexpr const char* kChecksumKey = "sar_checksum";
std::string checksum_of(nlohmann::json model) {
  model["learner"]["attributes"].erase(kChecksumKey);
  const std::string text = model.dump();
  std::uint64_t hash = 0xcbf29ce484222325ULL;
  for (const char c : text) hash = (hash ^ static_cast<unsigned char>(c)) * 0x100000001b3ULL;
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(hash));
  return hex;
}

// XGBoost 1.7 trusts the model it reads: copies cut short or with bytes changed crashed or hung
// it in a probe. So the file is read by nlohmann-json's checked UBJSON reader, the trees are
// checked for everything XGBoost indexes by, and XGBoost is given that checked document as JSON
// text, never the file's bytes (where two readers could disagree: a key given twice, bytes it
// skips). This pass comes first: the binary reader recurses once per level, and a container may
// claim more values than the file could hold (with no bytes per value, it would loop that long).
class ContainerLimits : public nlohmann::json_sax<nlohmann::json> {
 public:
  static constexpr int kMaxDepth = 16;  // an XGBoost model nests 7 deep
  explicit ContainerLimits(std::size_t file_bytes) : file_bytes_(file_bytes) {}
  bool refused = false;
  bool null() override { return value(); }
  bool boolean(bool) override { return value(); }
  bool number_integer(number_integer_t) override { return value(); }
  bool number_unsigned(number_unsigned_t) override { return value(); }
  bool number_float(number_float_t, const string_t&) override { return value(); }
  bool string(string_t&) override { return value(); }
  bool binary(binary_t&) override { return value(); }
  bool start_object(std::size_t count) override { return enter(count); }
  bool key(string_t&) override { return true; }
  bool end_object() override { return --depth_, true; }
  bool start_array(std::size_t count) override { return enter(count); }
  bool end_array() override { return --depth_, true; }
  bool parse_error(std::size_t, const std::string&, const nlohmann::detail::exception&) override {
    return false;
  }

 private:
  bool value() { return !(refused = refused || ++values_ > file_bytes_); }
  bool enter(std::size_t count) {
    const bool too_many = count != static_cast<std::size_t>(-1) && count > file_bytes_;
    refused = refused || too_many || ++depth_ > kMaxDepth;
    return !refused;
  }
  std::size_t file_bytes_, values_ = 0;
  int depth_ = 0;
};

// What RegTree::LoadModel and the predictor index by, per tree: arrays as long as the tree, every
// node after its parent and named by it as a child, splits on this build's features, no
// categorical or vector leaves; and one tree per boosting round, each in its own slot.
void check_tree(const nlohmann::json& tree, std::size_t index, const std::string& where) {
  const std::string at = where + ": tree " + std::to_string(index) + ": ";
  auto integer = [&](const nlohmann::json& v) {
    if (!v.is_number_integer()) throw InputError(at + "an index is not an integer");
    return v.get<std::int64_t>();
  };
  const nlohmann::json& param = tree.at("tree_param");
  const std::string& count_text = param.at("num_nodes").get_ref<const std::string&>();
  std::int64_t node_count = -1;
  if (std::from_chars(count_text.data(), count_text.data() + count_text.size(), node_count).ptr !=
      count_text.data() + count_text.size())
    node_count = -1;
  if (node_count < 1) throw InputError(at + "num_nodes is not a count");
  if (integer(tree.at("id")) != static_cast<std::int64_t>(index))
    throw InputError(at + "its id is not its place");
  if (param.at("num_deleted") != "0" || param.at("size_leaf_vector") != "0" ||
      param.at("num_feature") != std::to_string(region_feature_count()))
    throw InputError(at + "deleted nodes, vector leaves or other features, which this build never writes");
  for (const char* key : {"categories", "categories_nodes", "categories_segments", "categories_sizes"})
    if (!tree.at(key).empty()) throw InputError(at + "categorical splits, which this build never writes");
  const auto n = static_cast<std::size_t>(node_count);
  for (const char* key : {"left_children", "right_children", "parents", "split_indices", "split_conditions",
                          "default_left", "base_weights", "loss_changes", "sum_hessian", "split_type"})
    if (!tree.at(key).is_array() || tree.at(key).size() != n)
      throw InputError(at + key + " does not hold num_nodes entries");
  const nlohmann::json &left = tree.at("left_children"), &right = tree.at("right_children");
  const nlohmann::json& parent = tree.at("parents");
  constexpr std::int64_t kNoParent = 2147483647;  // what XGBoost writes for the root
  if (integer(parent[0]) != kNoParent) throw InputError(at + "the root has a parent");
  for (std::size_t i = 0; i < n; ++i) {
    const std::string node = "node " + std::to_string(i);
    if (!tree["split_conditions"][i].is_number() || !std::isfinite(tree["split_conditions"][i].get<double>()))
      throw InputError(at + node + ": a split or leaf value is not a finite number");
    if (i > 0) {
      const std::int64_t p = integer(parent[i]);
      if (p < 0 || static_cast<std::size_t>(p) >= i ||
          (integer(left[static_cast<std::size_t>(p)]) != static_cast<std::int64_t>(i) &&
           integer(right[static_cast<std::size_t>(p)]) != static_cast<std::int64_t>(i)))
        throw InputError(at + node + ": its parent is not an earlier node naming it as a child");
    }
    const std::int64_t l = integer(left[i]), r = integer(right[i]);
    if (l == -1 && r == -1) continue;  // a leaf
    const auto in_tree = [&](std::int64_t c) { return c > static_cast<std::int64_t>(i) && c < node_count; };
    if (!in_tree(l) || !in_tree(r) || l == r ||
        integer(parent[static_cast<std::size_t>(l)]) != static_cast<std::int64_t>(i) ||
        integer(parent[static_cast<std::size_t>(r)]) != static_cast<std::int64_t>(i))
      throw InputError(at + node + ": its children are not two later nodes naming it as their parent");
    const std::int64_t feature = integer(tree["split_indices"][i]);
    if (feature < 0 || feature >= region_feature_count() || integer(tree["split_type"][i]) != 0)
      throw InputError(at + node + ": it splits on no feature of this build");
  }
}

nlohmann::json checked_model(const std::vector<std::uint8_t>& bytes, const std::string& where) {
  auto fail = [&](const std::string& why) { throw InputError(where + ": " + why); };
  ContainerLimits limits(bytes.size());
  nlohmann::json::sax_parse(bytes.begin(), bytes.end(), &limits, nlohmann::json::input_format_t::ubjson);
  if (limits.refused)
    fail("nested deeper than " + std::to_string(ContainerLimits::kMaxDepth) +
         " levels, or claiming more values than the file holds");
  nlohmann::json j;
  try {
    j = nlohmann::json::from_ubjson(bytes);
    (void)j.dump();  // strings that are not UTF-8 throw here, not later in the checksum
  } catch (const nlohmann::json::exception& e) {
    fail(std::string("not XGBoost's binary JSON (") + e.what() + ")");
  }
  const std::string features = std::to_string(region_feature_count());
  try {
    const nlohmann::json& learner = j.at("learner");
    const nlohmann::json& param = learner.at("learner_model_param");
    if (param.at("num_feature") != features)
      fail("trees over " + param.at("num_feature").dump() + " features, this build computes " + features);
    if (j.at("version").size() < 2 || j["version"][0] != 1 || j["version"][1] != 7)
      fail("written by XGBoost " + j["version"].dump() + ", this build reads 1.7's models");
    if (param.at("num_class") != "0" || param.at("num_target") != "1" ||
        learner.at("objective").at("name") != "binary:logistic" ||
        learner.at("gradient_booster").at("name") != "gbtree")
      fail("not boosted trees with one logistic score");
    if (!learner.at("attributes").is_object() || !learner.at("feature_names").empty() ||
        !learner.at("feature_types").empty())
      fail("named or typed features, which this build never writes");
    const nlohmann::json& model = learner.at("gradient_booster").at("model");
    const nlohmann::json& trees = model.at("trees");
    const nlohmann::json& counts = model.at("gbtree_model_param");
    if (!trees.is_array() || trees.empty() || counts.at("num_trees") != std::to_string(trees.size()) ||
        counts.at("num_parallel_tree") != "1" || counts.at("size_leaf_vector") != "0")
      fail("the tree count and the trees disagree");
    const nlohmann::json& tree_info = model.at("tree_info");  // each tree's output (one score: 0)
    if (!tree_info.is_array() || tree_info.size() != trees.size() ||
        !std::all_of(tree_info.begin(), tree_info.end(),
                     [](const nlohmann::json& v) { return v.is_number_integer() && v == 0; }))
      fail("tree_info is not one 0 per tree");
    for (std::size_t t = 0; t < trees.size(); ++t) check_tree(trees[t], t, where);
  } catch (const nlohmann::json::exception& e) {
    fail(std::string("not XGBoost's tree model (") + e.what() + ")");
  }
  return j;
}

}  // namespace

RegionModel RegionModel::train(const cv::Mat& features, const std::vector<int>& person,
                               const TrainOptions& options) {
  if (features.rows != static_cast<int>(person.size()) || features.cols != region_feature_count() ||
      features.type() != CV_32F)
    throw InputError("region model: features and labels do not match");
  const auto positives = std::count(person.begin(), person.end(), 1);
  if (positives == 0 || positives == static_cast<long>(person.size()))
    throw InputError("region model: training needs both persons and non-persons");
  const cv::Mat rows = features.isContinuous() ? features : features.clone();
  DMatrixHandle data = nullptr;
  check(XGDMatrixCreateFromMat(rows.ptr<float>(), static_cast<bst_ulong>(rows.rows),
                               static_cast<bst_ulong>(rows.cols), NAN, &data),
        "region model: training rows");
  const std::unique_ptr<void, int (*)(void*)> data_owner(data, XGDMatrixFree);
  std::vector<float> labels(person.begin(), person.end());
  check(XGDMatrixSetFloatInfo(data, "label", labels.data(), static_cast<bst_ulong>(labels.size())),
        "region model: labels");
  RegionModel m;
  m.booster_ = new_booster(&data, 1);
  void* booster = m.booster_.get();
  single_threaded(booster);
  set(booster, XGBoosterSetParam, "objective", "binary:logistic");
  set(booster, XGBoosterSetParam, "tree_method", "hist");
  set(booster, XGBoosterSetParam, "max_depth", std::to_string(options.max_depth));
  set(booster, XGBoosterSetParam, "eta", exact(options.learning_rate));
  set(booster, XGBoosterSetParam, "subsample", exact(options.row_share));
  set(booster, XGBoosterSetParam, "colsample_bytree", exact(options.feature_share));
  set(booster, XGBoosterSetParam, "min_child_weight", exact(options.min_leaf_weight));
  set(booster, XGBoosterSetParam, "seed", "0");
  for (int round = 0; round < options.trees; ++round)
    check(XGBoosterUpdateOneIter(booster, round, data), "region model: training");
  // The threshold: the score below which only (1 - keep) of the training persons fall.
  const std::vector<double> all = m.scores(rows);
  std::vector<double> scores;
  for (std::size_t i = 0; i < all.size(); ++i)
    if (person[i]) scores.push_back(all[i]);
  std::sort(scores.begin(), scores.end());
  const auto k =
      static_cast<std::size_t>((1.0 - options.keep_person_fraction) * static_cast<double>(scores.size()));
  m.day_threshold_ = m.night_threshold_ = scores[std::min(k, scores.size() - 1)];
  return m;
}

std::vector<double> RegionModel::scores(const cv::Mat& features) const {
  if (features.empty()) return {};
  if (features.cols != region_feature_count() || features.type() != CV_32F)
    throw InputError("region model: scored rows are not region features");
  const cv::Mat rows = features.isContinuous() ? features : features.clone();
  // The rows in place (NumPy's array interface, which XGBoost reads), scored as the margin: the
  // sum of the trees' leaves, before the logistic (positive = person).
  const std::string array = R"({"data": [)" + std::to_string(reinterpret_cast<std::uintptr_t>(rows.data)) +
                            R"(, true], "shape": [)" + std::to_string(rows.rows) + ", " +
                            std::to_string(rows.cols) + R"(], "typestr": "<f4", "version": 3})";
  const char* config = R"({"type": 1, "training": false, "iteration_begin": 0, "iteration_end": 0, )"
                       R"("strict_shape": false, "missing": NaN, "cache_id": 0})";
  const bst_ulong* shape = nullptr;
  bst_ulong dims = 0;
  const float* out = nullptr;
  check(XGBoosterPredictFromDense(booster_.get(), array.c_str(), config, nullptr, &shape, &dims, &out),
        "region model: scoring");
  if (dims != 1 || shape[0] != static_cast<bst_ulong>(rows.rows))
    throw InputError("region model: XGBoost returned " + std::to_string(dims) + "-dimensional scores");
  return {out, out + rows.rows};  // XGBoost's buffer is the thread's own until its next call
}

double RegionModel::score(const cv::Mat& features) const {
  if (features.rows != 1)
    throw InputError("region model: score() takes one row, not " + std::to_string(features.rows));
  return scores(features).front();
}

// The file is XGBoost's own model (Universal Binary JSON: XGBoost's tools and its Python package
// read it), the rest in its string attributes: the features' count, the thresholds and the
// checksum. A copy of the booster carries them, so a model other threads score with is never
// written to.
void RegionModel::save(const std::filesystem::path& file) const {
  const std::string where = file.string();
  const std::vector<std::uint8_t> trees = model_bytes(booster_.get(), "ubj", where);
  const std::shared_ptr<void> copy = new_booster(nullptr, 0);
  check(XGBoosterLoadModelFromBuffer(copy.get(), trees.data(), static_cast<bst_ulong>(trees.size())), where);
  set(copy.get(), XGBoosterSetAttr, "sar_feature_count", std::to_string(region_feature_count()));
  set(copy.get(), XGBoosterSetAttr, "sar_threshold_day", exact(day_threshold_));
  set(copy.get(), XGBoosterSetAttr, "sar_threshold_night", exact(night_threshold_));
  const nlohmann::json unsigned_model = nlohmann::json::from_ubjson(model_bytes(copy.get(), "ubj", where));
  set(copy.get(), XGBoosterSetAttr, kChecksumKey, checksum_of(unsigned_model));
  const std::vector<std::uint8_t> bytes = model_bytes(copy.get(), "ubj", where);
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  if (!out.flush()) throw InputError(where + ": cannot write the region model");
}

RegionModel RegionModel::load(const std::filesystem::path& file) {
  const std::string where = file.string();
  std::error_code error;
  const std::uintmax_t size_bytes = std::filesystem::file_size(file, error);
  if (error) throw InputError(where + ": region model not found or unreadable (" + error.message() + ")");
  // The shipped model is a few MB; its parsed form takes about 16 bytes per byte.
  constexpr std::uintmax_t kMaxBytes = 64ull << 20;
  if (size_bytes > kMaxBytes)
    throw InputError(where + ": " + std::to_string(size_bytes) + " bytes; a region model is at most 64 MiB");
  std::ifstream in(file, std::ios::binary);
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(size_bytes));
  if (!in.read(reinterpret_cast<char*>(bytes.data()), static_cast<std::streamsize>(size_bytes)))
    throw InputError(where + ": cannot read the region model");
  const std::string start(bytes.begin(),
                          bytes.begin() + static_cast<long>(std::min<std::uintmax_t>(size_bytes, 9)));
  const bool gzip = start.rfind("\x1f\x8b", 0) == 0;
  if (gzip || start.rfind("%YAML", 0) == 0 || start.rfind("<?xml", 0) == 0)
    throw InputError(
        where +
        ": an OpenCV file, the region model of an older build: train it again with `sar train thermal`");

  const nlohmann::json model = checked_model(bytes, where);
  const nlohmann::json& attributes = model.at("learner").at("attributes");
  auto attribute = [&](const char* key) -> std::string {
    const auto it = attributes.find(key);
    if (it == attributes.end() || !it->is_string())
      throw InputError(where + ": no " + key + " in it (not a model `sar train thermal` wrote)");
    return it->get<std::string>();
  };
  auto number = [&](const char* key) {
    const std::string text = attribute(key);
    double value = 0;
    const auto [end, failed] = std::from_chars(text.data(), text.data() + text.size(), value);
    if (text.empty() || failed != std::errc{} || end != text.data() + text.size() || !std::isfinite(value))
      throw InputError(where + ": " + key + " '" + text.substr(0, 40) + "' is not a finite number");
    return value;
  };
  if (attribute("sar_feature_count") != std::to_string(region_feature_count()))
    throw InputError(where + ": trained on " + attribute("sar_feature_count").substr(0, 20) +
                     " features, this build computes " + std::to_string(region_feature_count()));
  RegionModel m;
  m.day_threshold_ = number("sar_threshold_day");
  m.night_threshold_ = number("sar_threshold_night");
#ifndef FUZZING_BUILD_MODE_UNSAFE_FOR_PRODUCTION  // the fuzzer's mutations then reach XGBoost
  if (checksum_of(model) != attribute(kChecksumKey))
    throw InputError(where + ": its " + kChecksumKey + " does not match what it holds: the file is damaged");
#endif
  m.booster_ = new_booster(nullptr, 0);
  const std::string text = model.dump();
  check(XGBoosterLoadModelFromBuffer(m.booster_.get(), text.data(), static_cast<bst_ulong>(text.size())),
        where);
  bst_ulong features = 0;
  check(XGBoosterGetNumFeature(m.booster_.get(), &features), where);
  if (static_cast<int>(features) != region_feature_count())
    throw InputError(where + ": XGBoost reads " + std::to_string(features) +
                     " features in it, not this build's " + std::to_string(region_feature_count()));
  single_threaded(m.booster_.get());
  return m;
}

}  // namespace sar::detection
