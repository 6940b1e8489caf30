// Palettes: a gradient through each palette comes back monotone after JPEG; on the real DJI
// thermal stills, the warm end of the recovered palette is the ironbow's bright end.
#include <sar/flight/dji.hpp>
#include <sar/flight/palette.hpp>
#include <sar/geo/error.hpp>

#include "test_data.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <numeric>
#include <random>

namespace sar::flight {
namespace {

// A horizontal gradient through the palette (column x at position x / (width - 1)), with sensor
// noise, through JPEG as a camera writes it.
cv::Mat gradient(const Palette& p, int width, int height, int quality) {
  cv::Mat img(height, width, CV_8UC3);
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0, 2.0);
  const auto& c = p.colours();
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const double s = static_cast<double>(x) / (width - 1) * (c.size() - 1);
      const std::size_t i = std::min(static_cast<std::size_t>(s), c.size() - 2);
      const double w = s - static_cast<double>(i);
      cv::Vec3b v;
      for (int k = 0; k < 3; ++k) v[k] = cv::saturate_cast<uchar>((1 - w) * c[i][k] + w * c[i + 1][k] + noise(rng));
      img.at<cv::Vec3b>(y, x) = v;
    }
  std::vector<uchar> jpeg;
  cv::imencode(".jpg", img, jpeg, {cv::IMWRITE_JPEG_QUALITY, quality});
  return cv::imdecode(jpeg, cv::IMREAD_COLOR);
}

// Spearman's rank correlation of two equally long series.
double spearman(const std::vector<double>& a, const std::vector<double>& b) {
  auto ranks = [](const std::vector<double>& v) {
    std::vector<std::size_t> order(v.size());
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(), [&](std::size_t i, std::size_t j) { return v[i] < v[j]; });
    std::vector<double> r(v.size());
    for (std::size_t k = 0; k < order.size();) {
      std::size_t e = k;
      while (e + 1 < order.size() && v[order[e + 1]] == v[order[k]]) ++e;
      for (std::size_t m = k; m <= e; ++m) r[order[m]] = 0.5 * static_cast<double>(k + e);
      k = e + 1;
    }
    return r;
  };
  const auto ra = ranks(a), rb = ranks(b);
  const double ma = std::accumulate(ra.begin(), ra.end(), 0.0) / ra.size();
  const double mb = std::accumulate(rb.begin(), rb.end(), 0.0) / rb.size();
  double sab = 0, saa = 0, sbb = 0;
  for (std::size_t i = 0; i < ra.size(); ++i) {
    sab += (ra[i] - ma) * (rb[i] - mb);
    saa += (ra[i] - ma) * (ra[i] - ma);
    sbb += (rb[i] - mb) * (rb[i] - mb);
  }
  return sab / std::sqrt(saa * sbb);
}

// Mean warmth of each band of 16 columns: strictly increasing when the mapping is monotone.
void expect_monotone(const cv::Mat& warmth, const std::string& what) {
  double previous = -1;
  std::vector<double> truth, got;
  for (int x0 = 0; x0 + 16 <= warmth.cols; x0 += 16) {
    const double m = cv::mean(warmth(cv::Rect(x0, 0, 16, warmth.rows)))[0];
    EXPECT_GT(m, previous) << what << ": columns " << x0 << "-" << x0 + 15;
    previous = m;
  }
  for (int y = 0; y < warmth.rows; y += 4)
    for (int x = 0; x < warmth.cols; ++x) {
      truth.push_back(x);
      got.push_back(warmth.at<uchar>(y, x));
    }
  EXPECT_GT(spearman(truth, got), 0.99) << what;
}

class PaletteGradient : public ::testing::TestWithParam<std::string> {};

TEST_P(PaletteGradient, RecoveredFromTheImageComesBackMonotone) {
  const Palette truth = Palette::named(GetParam());
  const cv::Mat img = gradient(truth, 512, 96, 90);
  if (GetParam() == "black_hot") {
    // Bright is cold here: only the name can say so; recovery takes the darker end as cold.
    const cv::Mat w = Palette::recover({img}).to_warmth(img);
    EXPECT_LT(cv::mean(w(cv::Rect(480, 0, 32, 96)))[0], cv::mean(w(cv::Rect(0, 0, 32, 96)))[0]);
    expect_monotone(truth.to_warmth(img), "named black_hot");
    return;
  }
  const Palette recovered = Palette::recover({img});
  expect_monotone(recovered.to_warmth(img), "recovered " + GetParam());
  expect_monotone(truth.to_warmth(img), "named " + GetParam());
  EXPECT_LT(recovered.mean_distance(img), 6.0) << GetParam();
}

INSTANTIATE_TEST_SUITE_P(Palettes, PaletteGradient, ::testing::ValuesIn(Palette::names()));

TEST(Palette, AColourPhotographIsNotAPaletteImage) {
  // Three independent colour fields: no single curve runs through them.
  cv::Mat img(128, 128, CV_8UC3);
  cv::randu(img, cv::Scalar::all(0), cv::Scalar::all(255));
  EXPECT_THROW((void)Palette::recover({img}), InputError);
  EXPECT_THROW((void)Palette::recover({cv::Mat(8, 8, CV_8UC3, cv::Scalar(10, 20, 30))}), InputError);
  EXPECT_THROW((void)Palette::named("sepia"), InputError);
}

TEST(Palette, RealDjiStillsWarmWhereTheIronbowIsBright) {
  SAR_REQUIRE_SHARED_DATA("dji-h20t");
  std::vector<cv::Mat> frames;
  for (const auto& e : std::filesystem::directory_iterator(sar::test::shared_data_dir() / "dji-h20t"))
    if (e.path().extension() == ".JPG") frames.push_back(cv::imread(e.path().string(), cv::IMREAD_COLOR));
  ASSERT_EQ(frames.size(), 20u);
  const Palette p = Palette::recover(frames);
  // The ironbow-like palette runs dark purple -> red -> yellow -> white: along it, brightness
  // rises, so the warm regions of the palette image are its bright ones.
  for (std::size_t i = 0; i < frames.size(); i += 5) {
    const cv::Mat w = p.to_warmth(frames[i]);
    cv::Mat grey;
    cv::cvtColor(frames[i], grey, cv::COLOR_BGR2GRAY);
    std::vector<double> lum, warm;
    for (int y = 0; y < grey.rows; y += 3)
      for (int x = 0; x < grey.cols; x += 3) {
        lum.push_back(grey.at<uchar>(y, x));
        warm.push_back(w.at<uchar>(y, x));
      }
    EXPECT_GT(spearman(lum, warm), 0.9) << "frame " << i;
    // JPEG's subsampled colour spreads the palette into a band about 28 colour units wide (the
    // brightness stays sharp, and places each pixel along the curve).
    EXPECT_LT(p.mean_distance(frames[i]), 32.0) << "frame " << i;
    // The brightest and darkest tenth of the pixels: warm and cold.
    double lo = 0, hi = 0;
    cv::minMaxLoc(grey, &lo, &hi);
    EXPECT_GT(cv::mean(w, grey > lo + 0.9 * (hi - lo))[0], 180.0) << "frame " << i;
    EXPECT_LT(cv::mean(w, grey < lo + 0.1 * (hi - lo))[0], 60.0) << "frame " << i;
  }
}

}  // namespace
}  // namespace sar::flight
