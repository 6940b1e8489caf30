// Burned-in overlays: text that stays while the scene moves, and letterbox bars, are masked and
// filled; the moving scene is not.
#include <sar/flight/overlay.hpp>
#include <sar/geo/error.hpp>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

namespace sar::flight {
namespace {

// A scene moving under the camera (noise texture shifted per frame), with a logo and text burned
// in at fixed places and black bars above and below.
std::vector<cv::Mat> frames_with_overlay(int count) {
  // Ground of a thermal camera's contrast (automatic gain spreads it over the grey levels).
  cv::Mat world(800, 1200, CV_8UC1);
  cv::randu(world, cv::Scalar(0), cv::Scalar(255));
  cv::GaussianBlur(world, world, {0, 0}, 1.0);
  std::vector<cv::Mat> out;
  for (int k = 0; k < count; ++k) {
    cv::Mat f = world(cv::Rect(31 * k, 17 * k, 640, 512)).clone();
    f(cv::Rect(0, 0, 640, 24)).setTo(0);
    f(cv::Rect(0, 488, 640, 24)).setTo(0);
    cv::putText(f, "DJI M300 22.5962N 114.0073E", {20, 60}, cv::FONT_HERSHEY_SIMPLEX, 0.7, cv::Scalar(255), 2);
    cv::circle(f, {590, 450}, 12, cv::Scalar(250), -1);  // a warm-looking logo
    out.push_back(f);
  }
  return out;
}

TEST(Overlay, TextLogoAndBarsThatStayAreMaskedTheSceneIsNot) {
  const auto frames = frames_with_overlay(8);
  const OverlayMask m = find_overlay(frames);
  ASSERT_FALSE(m.mask.empty()) << m.note;
  EXPECT_TRUE(m.note.empty()) << m.note;
  EXPECT_EQ(m.border_rows, 48);
  EXPECT_EQ(m.border_cols, 0);
  EXPECT_GT(m.static_pixels, 500);
  // The text, the logo and the bars are under the mask...
  cv::Mat text = cv::Mat::zeros(frames[0].size(), CV_8UC1);
  cv::putText(text, "DJI M300 22.5962N 114.0073E", {20, 60}, cv::FONT_HERSHEY_SIMPLEX, 0.7, cv::Scalar(255), 2);
  cv::circle(text, {590, 450}, 12, cv::Scalar(255), -1);
  const int drawn = cv::countNonZero(text);
  EXPECT_GE(cv::countNonZero(text & m.mask), 0.95 * drawn);
  // ...and little else: the bars plus the overlay's rim.
  const int bars = 2 * 24 * 640;
  EXPECT_LT(cv::countNonZero(m.mask) - bars, 4 * drawn);
  // Filled, the logo is no longer a warm spot.
  cv::Mat f = frames[3].clone();
  fill_masked(f, m.mask);
  EXPECT_LT(cv::mean(f(cv::Rect(582, 442, 16, 16)))[0], 200.0);
}

TEST(Overlay, FewFramesOrAStillSceneMaskNoText) {
  const auto frames = frames_with_overlay(2);
  const OverlayMask few = find_overlay(frames);
  EXPECT_EQ(few.static_pixels, 0);
  EXPECT_NE(few.note.find("at least 3"), std::string::npos);
  EXPECT_EQ(few.border_rows, 48);  // the bars are still found
  const OverlayMask still = find_overlay({frames[0], frames[0], frames[0]});
  EXPECT_EQ(still.static_pixels, 0);
  EXPECT_NE(still.note.find("hardly moves"), std::string::npos);
}

TEST(Overlay, RectanglesAndSixteenBitFill) {
  const cv::Mat m = mask_of_rectangles({{0, 0, 300, 100}, {600, 500, 100, 100}}, {640, 512});
  EXPECT_EQ(cv::countNonZero(m), 300 * 100 + 40 * 12);
  cv::Mat counts(512, 640, CV_16UC1, cv::Scalar(30000));
  counts(cv::Rect(10, 10, 50, 20)).setTo(60000);  // "text"
  fill_masked(counts, m);
  double lo = 0, hi = 0;
  cv::minMaxLoc(counts, &lo, &hi);
  EXPECT_NEAR(hi, 30000, 200);
  EXPECT_THROW(fill_masked(counts, cv::Mat::zeros(10, 10, CV_8UC1) + 1), InputError);
}

}  // namespace
}  // namespace sar::flight
