// Burned-in overlays: static pixels over a moving scene, flat borders; filled by inpainting.
#include <sar/flight/overlay.hpp>
#include <sar/geo/error.hpp>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>

namespace sar::flight {
namespace {

// A burned-in pixel's median absolute deviation over the frames, in grey levels: what video
// compression's ringing leaves of a constant (its range is larger: a block's error jumps now and
// then with the scene behind it). A moving scene's pixels see a new place in every frame.
constexpr int kStaticDeviation = 3;
constexpr int kMinStaticBlob_px = 6;   // smaller static specks are chance
constexpr double kMaxStaticShare = 0.05;  // on-screen data covers less; more is a scene not moving
constexpr int kBorderRange = 6;        // a letterbox row or column: this flat in every frame

cv::Mat grey(const cv::Mat& m) {
  cv::Mat g;
  if (m.channels() == 3) {
    cv::cvtColor(m, g, cv::COLOR_BGR2GRAY);
  } else if (m.depth() == CV_16U) {
    double lo = 0, hi = 0;
    cv::minMaxLoc(m, &lo, &hi);
    m.convertTo(g, CV_8U, hi > lo ? 255.0 / (hi - lo) : 1.0, hi > lo ? -lo * 255.0 / (hi - lo) : 0.0);
  } else {
    g = m;
  }
  return g;
}

// A line of pixels is flat when its values span at most kBorderRange in every frame.
bool flat(const std::vector<cv::Mat>& greys, const cv::Rect& line) {
  for (const cv::Mat& g : greys) {
    double lo = 0, hi = 0;
    cv::minMaxLoc(g(line), &lo, &hi);
    if (hi - lo > kBorderRange) return false;
  }
  return true;
}

}  // namespace

OverlayMask find_overlay(const std::vector<cv::Mat>& frames) {
  OverlayMask out;
  if (frames.empty()) return out;
  std::vector<cv::Mat> greys;
  for (const cv::Mat& f : frames) {
    if (f.size() != frames.front().size()) throw InputError("overlay: frames of different sizes");
    greys.push_back(grey(f));
  }
  const cv::Size size = greys.front().size();
  cv::Mat mask = cv::Mat::zeros(size, CV_8UC1);

  // Letterbox and pillarbox: flat rows from the top and bottom, flat columns from either side
  // (never more than a third of the image).
  auto count = [&](int n, auto line_at) {
    int k = 0;
    while (k < n / 3 && flat(greys, line_at(k))) ++k;
    return k;
  };
  const int top = count(size.height, [&](int k) { return cv::Rect(0, k, size.width, 1); });
  const int bottom = count(size.height, [&](int k) { return cv::Rect(0, size.height - 1 - k, size.width, 1); });
  const int left = count(size.width, [&](int k) { return cv::Rect(k, 0, 1, size.height); });
  const int right = count(size.width, [&](int k) { return cv::Rect(size.width - 1 - k, 0, 1, size.height); });
  if (top) mask(cv::Rect(0, 0, size.width, top)).setTo(255);
  if (bottom) mask(cv::Rect(0, size.height - bottom, size.width, bottom)).setTo(255);
  if (left) mask(cv::Rect(0, 0, left, size.height)).setTo(255);
  if (right) mask(cv::Rect(size.width - right, 0, right, size.height)).setTo(255);
  out.border_rows = top + bottom;
  out.border_cols = left + right;

  // Burned-in text and logos: what stays while the scene moves.
  if (greys.size() < 3) {
    out.note = "burned-in overlays need at least 3 frames to be found (" + std::to_string(greys.size()) + " given)";
  } else {
    cv::Mat deviation(size, CV_8UC1);
    std::vector<uchar> v(greys.size()), dev(greys.size());
    for (int y = 0; y < size.height; ++y)
      for (int x = 0; x < size.width; ++x) {
        for (std::size_t k = 0; k < greys.size(); ++k) v[k] = greys[k].at<uchar>(y, x);
        const auto mid = v.begin() + static_cast<long>(v.size() / 2);
        std::nth_element(v.begin(), mid, v.end());
        const int median = *mid;
        for (std::size_t k = 0; k < v.size(); ++k) dev[k] = static_cast<uchar>(std::abs(v[k] - median));
        const auto dmid = dev.begin() + static_cast<long>(dev.size() / 2);
        std::nth_element(dev.begin(), dmid, dev.end());
        deviation.at<uchar>(y, x) = *dmid;
      }
    cv::Mat still = deviation <= kStaticDeviation;
    still.setTo(0, mask);  // borders are counted above
    const double share = cv::countNonZero(still) / static_cast<double>(size.area());
    if (share > kMaxStaticShare) {
      out.note = "the scene hardly moves between the frames (" + std::to_string(static_cast<int>(share * 100)) +
                 " % of pixels unchanged), so burned-in overlays cannot be told from it";
    } else {
      cv::Mat labels, stats, centroids;
      const int n = cv::connectedComponentsWithStats(still, labels, stats, centroids, 8);
      cv::Mat keep = cv::Mat::zeros(size, CV_8UC1);
      for (int i = 1; i < n; ++i)
        if (stats.at<int>(i, cv::CC_STAT_AREA) >= kMinStaticBlob_px) keep.setTo(255, labels == i);
      // Compression's blocks along an overlay's edges change with the scene behind them: close the
      // gaps they leave, and take the anti-aliased rim too.
      cv::morphologyEx(keep, keep, cv::MORPH_CLOSE, cv::getStructuringElement(cv::MORPH_ELLIPSE, {9, 9}));
      out.static_pixels = cv::countNonZero(keep);
      cv::dilate(keep, keep, cv::getStructuringElement(cv::MORPH_ELLIPSE, {5, 5}));
      mask |= keep;
    }
  }
  if (cv::countNonZero(mask) > 0) out.mask = mask;
  return out;
}

cv::Mat read_mask(const std::filesystem::path& file, cv::Size size) {
  const cv::Mat m = cv::imread(file.string(), cv::IMREAD_GRAYSCALE);
  if (m.empty()) throw InputError(file.string() + ": cannot read the mask image");
  if (m.size() != size)
    throw InputError(file.string() + ": mask is " + std::to_string(m.cols) + "x" + std::to_string(m.rows) +
                     ", the thermal frames are " + std::to_string(size.width) + "x" + std::to_string(size.height));
  return m > 0;
}

cv::Mat mask_of_rectangles(const std::vector<cv::Rect>& rectangles, cv::Size size) {
  cv::Mat m = cv::Mat::zeros(size, CV_8UC1);
  for (const cv::Rect& r : rectangles) {
    const cv::Rect clipped = r & cv::Rect({0, 0}, size);
    if (clipped.area() > 0) m(clipped).setTo(255);
  }
  return m;
}

void fill_masked(cv::Mat& image, const cv::Mat& mask) {
  if (mask.empty() || cv::countNonZero(mask) == 0) return;
  if (mask.size() != image.size()) throw InputError("overlay mask: its size differs from the frame's");
  if (image.type() != CV_8UC1 && image.type() != CV_16UC1)
    throw InputError("overlay mask: frames must be single-channel to fill");
  // Normalised convolution: each masked pixel takes the mean of the scene pixels in a box around
  // it; boxes grow until every hole is filled (a box filter costs the same at any size, so a
  // letterbox bar fills as fast as a line of text).
  cv::Mat valid, value;
  cv::bitwise_not(mask > 0, valid);
  valid.convertTo(valid, CV_32F, 1.0 / 255);
  image.convertTo(value, CV_32F);
  cv::Mat weighted = value.mul(valid);
  cv::Mat filled = value.clone(), done = valid.clone();
  for (int box = 7; cv::countNonZero(done < 0.5) > 0; box = 2 * box + 1) {
    cv::Mat num, den;
    cv::blur(weighted, num, {box, box}, {-1, -1}, cv::BORDER_REFLECT);
    cv::blur(valid, den, {box, box}, {-1, -1}, cv::BORDER_REFLECT);
    const cv::Mat reach = (den > 1e-6) & (done < 0.5);
    cv::Mat mean = num / cv::max(den, 1e-6);
    mean.copyTo(filled, reach);
    done.setTo(1.0, reach);
    if (box > 4 * std::max(image.rows, image.cols)) break;  // a mask over everything: nothing to fill from
  }
  filled.convertTo(image, image.type());
}

}  // namespace sar::flight
