// The Kruppa cascades meet real human appearance (vtest.avi walkers), placed and rotated in a
// window the way a body lies on the ground, and stay quiet on flat and noise texture.
#include <sar/detection/classifier.hpp>
#include <sar/geo/rotation.hpp>

#include <sar/sim/pedestrians.hpp>
#include "test_data.hpp"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cstdio>
#include <random>

#include <gtest/gtest.h>

namespace sar::detection {
namespace {

// Pastes a crop, rotated so its upright axis points along axis_rad, into a grass-grey canvas.
cv::Mat place_rotated(const sar::sim::PedestrianCrop& crop, double axis_rad, cv::Point2d& centre) {
  cv::Mat canvas(400, 400, CV_8UC3, cv::Scalar(70, 110, 90));
  centre = {200, 200};
  const cv::Point2f c(crop.bgr.cols / 2.0f, crop.bgr.rows / 2.0f);
  // The crop's upright axis is +v (90 deg); turn it to axis_rad.
  cv::Mat m = cv::getRotationMatrix2D(c, -(axis_rad - M_PI / 2) * 180.0 / M_PI, 1.0);
  m.at<double>(0, 2) += centre.x - c.x;
  m.at<double>(1, 2) += centre.y - c.y;
  cv::Mat warped, mask;
  cv::warpAffine(crop.bgr, warped, m, canvas.size());
  cv::Mat ones(crop.bgr.size(), CV_8U, cv::Scalar(255));
  cv::warpAffine(ones, mask, m, canvas.size(), cv::INTER_NEAREST);
  warped.copyTo(canvas, mask);
  return canvas;
}

class Cascades : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!std::filesystem::exists(BodyClassifier::default_cascade_dir() / "haarcascade_fullbody.xml"))
      GTEST_SKIP() << "Kruppa cascades not found at " << BodyClassifier::default_cascade_dir() << " (opencv-data)";
    video_ = sar::sim::vtest_avi();
    if (!video_) GTEST_SKIP() << "vtest.avi not found (opencv-doc; scripts/setup unpacks it into .cache/)";
    classifier_.emplace(BodyClassifier::default_cascade_dir(), ClassifierConfig{});
  }
  std::optional<std::filesystem::path> video_;
  std::optional<BodyClassifier> classifier_;
};

TEST_F(Cascades, FireOnRealWalkersAtAnyHeading) {
  const auto crops = sar::sim::pedestrian_crops(*video_, 0, 400, 60);  // one crop per walker and second
  ASSERT_GE(crops.size(), 20u) << "background subtraction found too few walkers";
  int upright = 0, tried = 0, fired = 0;
  for (const auto& crop : crops) {
    const double length_px = 0.75 * crop.bgr.rows;  // the walker without the crop's margin
    const Eigen::Vector2d centre(crop.bgr.cols / 2.0, crop.bgr.rows / 2.0);
    if (!classifier_->classify(crop.bgr, centre, length_px, M_PI / 2).body()) continue;
    ++upright;
    for (double heading_deg : {0.0, 35.0, 120.0, 200.0, 290.0}) {
      const double axis = geo::deg_to_rad(heading_deg);
      cv::Point2d c;
      const cv::Mat scene = place_rotated(crop, axis, c);
      ++tried;
      fired += classifier_->classify(scene, {c.x, c.y}, length_px, axis).body();
    }
  }
  // The cascades fire on a good share of real walkers upright...
  EXPECT_GE(upright, static_cast<int>(crops.size()) / 4) << upright << " of " << crops.size();
  // ...and the rotated window brings every heading back to upright (measured: 147 of 190; the
  // two resamplings, placing and de-rotating, cost the weakest hits).
  EXPECT_GE(fired, tried * 7 / 10) << fired << " of " << tried;
}

TEST_F(Cascades, QuietOnFlatAndNoiseTexture) {
  cv::Mat flat(300, 300, CV_8UC3, cv::Scalar(70, 110, 90));
  int fired = 0, tried = 0;
  cv::RNG rng(11);
  for (int i = 0; i < 10; ++i) {
    cv::Mat noise(300, 300, CV_8UC3);
    rng.fill(noise, cv::RNG::UNIFORM, cv::Scalar::all(0), cv::Scalar::all(256));
    for (const cv::Mat* img : {&flat, &noise}) {
      for (double axis : {0.0, 1.0, 2.0}) {
        ++tried;
        fired += classifier_->classify(*img, {150, 150}, 60, axis).body();
      }
    }
  }
  EXPECT_EQ(fired, 0) << fired << " of " << tried;
}

// A candidate no cascade fires on costs every scan: three cascades at both ends. One that is
// recognised stops at the first cascade that fires (full, lower, upper body; upright, then flipped).
TEST_F(Cascades, ScansStopAtTheFirstHitAndAllRunWhenNoneFires) {
  const cv::Mat flat(300, 300, CV_8UC3, cv::Scalar(70, 110, 90));
  EXPECT_EQ(classifier_->classify(flat, {150, 150}, 60, 0.4).scans, 6);
  ClassifierConfig one_end;
  one_end.try_both_ends = false;
  EXPECT_EQ(BodyClassifier(BodyClassifier::default_cascade_dir(), one_end).classify(flat, {150, 150}, 60, 0.4).scans, 3);
  ClassifierConfig no_upper;
  no_upper.use_upperbody = false;
  EXPECT_EQ(BodyClassifier(BodyClassifier::default_cascade_dir(), no_upper).classify(flat, {150, 150}, 60, 0.4).scans, 4);

  ClassifierConfig every_scan;
  every_scan.stop_at_first_hit = false;
  every_scan.hog_verify = false;
  BodyClassifier all(BodyClassifier::default_cascade_dir(), every_scan);
  int recognised = 0, by_fullbody_upright = 0;
  for (const auto& crop : sar::sim::pedestrian_crops(*video_, 0, 400, 60)) {
    const double length_px = 0.75 * crop.bgr.rows;
    const Eigen::Vector2d centre(crop.bgr.cols / 2.0, crop.bgr.rows / 2.0);
    const Classification c = classifier_->classify(crop.bgr, centre, length_px, M_PI / 2);
    // Without stopping, every cascade scans upright and, unless it fired there, flipped.
    const Classification a = all.classify(crop.bgr, centre, length_px, M_PI / 2);
    const int missed = !a.fullbody + !a.lowerbody + !a.upperbody;
    EXPECT_GE(a.scans, 3 + missed);
    EXPECT_LE(a.scans, 6);
    if (!c.cascade_fired()) {
      EXPECT_EQ(c.scans, 6);
      continue;
    }
    ++recognised;
    // The first hit ends the scans: exactly one cascade is marked, and the scans before it missed.
    EXPECT_EQ(c.fullbody + c.lowerbody + c.upperbody, 1);
    const int position = c.fullbody ? 1 : c.lowerbody ? 2 : 3;  // within its pass
    EXPECT_TRUE(c.scans == position || c.scans == 3 + position) << c.scans;
    by_fullbody_upright += c.fullbody && c.scans == 1;
  }
  EXPECT_GE(recognised, 10);
  EXPECT_GE(by_fullbody_upright, 1);
}

TEST(BodyClassifier, MissingCascadeFolderIsNamed) {
  try {
    BodyClassifier c("/nonexistent/cascades", {});
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/cascades/haarcascade_fullbody.xml"), std::string::npos);
  }
}

// The part cascades scan only their end of the upright window: on real walkers the upper-body
// cascade keeps its hits with the band (the head is at the top of the window), and a walker shifted
// down so that its upper body lies in the bottom third is no longer scanned there.
TEST_F(Cascades, PartCascadesScanTheirEndOfTheWindow) {
  const auto crops = sar::sim::pedestrian_crops(*video_, 0, 400, 60);
  ClassifierConfig only_upper;
  only_upper.min_neighbors = 0;  // data/missions/paper.json's settings: more part hits to count
  only_upper.scale_factor = 1.1;
  only_upper.use_fullbody = only_upper.use_lowerbody = false;
  only_upper.try_both_ends = false;
  only_upper.hog_verify = false;
  ClassifierConfig whole = only_upper;
  whole.upper_rows_share = 1.0;
  BodyClassifier banded(BodyClassifier::default_cascade_dir(), only_upper);
  BodyClassifier unbanded(BodyClassifier::default_cascade_dir(), whole);
  int centred_banded = 0, centred_whole = 0, shifted_banded = 0, shifted_whole = 0;
  for (const auto& crop : crops) {
    const double length_px = 0.75 * crop.bgr.rows;
    cv::Mat canvas(3 * crop.bgr.rows, 3 * crop.bgr.cols, CV_8UC3, cv::Scalar(70, 110, 90));
    crop.bgr.copyTo(canvas(cv::Rect(crop.bgr.cols, crop.bgr.rows, crop.bgr.cols, crop.bgr.rows)));
    const Eigen::Vector2d centre(1.5 * crop.bgr.cols, 1.5 * crop.bgr.rows);
    centred_banded += banded.classify(canvas, centre, length_px, M_PI / 2).upperbody;
    centred_whole += unbanded.classify(canvas, centre, length_px, M_PI / 2).upperbody;
    // The window centred half a body above the walker: its head at the window's middle row.
    const Eigen::Vector2d above = centre - Eigen::Vector2d(0, 0.5 * length_px);
    shifted_banded += banded.classify(canvas, above, length_px, M_PI / 2).upperbody;
    shifted_whole += unbanded.classify(canvas, above, length_px, M_PI / 2).upperbody;
  }
  std::printf("upper body on %zu walkers: centred %d banded / %d whole window; head at mid-window %d / %d\n",
              crops.size(), centred_banded, centred_whole, shifted_banded, shifted_whole);
  EXPECT_GE(centred_whole, 10);
  EXPECT_GE(centred_banded, centred_whole * 9 / 10);
  EXPECT_GE(shifted_whole, 5);
  EXPECT_LE(shifted_banded, shifted_whole / 2);
}

TEST(BodyClassifier, RowBandsOutOfRangeNameTheKey) {
  ClassifierConfig c;
  c.lower_rows_share = 0.1;
  try {
    BodyClassifier b(BodyClassifier::default_cascade_dir(), c);
    FAIL() << "accepted lower_rows_share 0.1";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("detection.classifier.lower_rows_share"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace sar::detection

namespace sar::detection {
namespace {

// Real aerial ground, no one lying in it (Phantom 4 RTK frames over a river bank, manned-aircraft
// frames over a town: ../shared/data/orthority): body-sized windows at random places and axes are
// almost never a body, with the unsharp mask the blur needs and without it.
TEST(BodyClassifier, QuietOnRealAerialGround) {
  SAR_REQUIRE_SHARED_DATA("orthority");
  if (!std::filesystem::exists(BodyClassifier::default_cascade_dir() / "haarcascade_fullbody.xml"))
    GTEST_SKIP() << "Kruppa cascades not found at " << BodyClassifier::default_cascade_dir() << " (opencv-data)";
  const auto dir = sar::test::shared_data_dir() / "orthority";
  std::vector<cv::Mat> frames;
  for (const char* name : {"odm/images/100_0005_0018.tif", "odm/images/100_0005_0136.tif",
                           "ngi/3324c_2015_1004_05_0182_RGB.tif", "ngi/3324c_2015_1004_06_0251_RGB.tif"}) {
    frames.push_back(cv::imread((dir / name).string(), cv::IMREAD_COLOR));
    ASSERT_FALSE(frames.back().empty()) << name;
  }
  ClassifierConfig soft;
  soft.sharpen_gain = 0;
  for (const ClassifierConfig& config : {ClassifierConfig{}, soft}) {
    BodyClassifier classifier(BodyClassifier::default_cascade_dir(), config);
    std::mt19937 rng(3);
    int windows = 0, bodies = 0;
    for (const cv::Mat& f : frames)
      for (const double body_px : {30.0, 45.0})
        for (int i = 0; i < 150; ++i) {
          const Eigen::Vector2d px(std::uniform_real_distribution<double>(body_px, f.cols - body_px)(rng),
                                   std::uniform_real_distribution<double>(body_px, f.rows - body_px)(rng));
          ++windows;
          bodies += classifier.classify(f, px, body_px, std::uniform_real_distribution<double>(-M_PI, M_PI)(rng)).body();
        }
    std::printf("sharpen gain %.1f: %d of %d windows of real ground classified as bodies\n", config.sharpen_gain, bodies,
                windows);
    EXPECT_LE(bodies, windows / 100) << "sharpen gain " << config.sharpen_gain;
  }
}

}  // namespace
}  // namespace sar::detection

namespace sar::detection {
namespace {

double centroid_offset_px(const cv::Mat& window) {
  // Intensity-weighted centre of what stands above the background, against the window's centre
  // (index coordinates: the body's centre is put at half the window's size).
  double sx = 0, sy = 0, sw = 0;
  for (int r = 0; r < window.rows; ++r)
    for (int c = 0; c < window.cols; ++c) {
      const double w = std::max(0.0, window.at<uchar>(r, c) - 110.0);
      sx += w * c, sy += w * r, sw += w;
    }
  return std::hypot(sx / sw - 0.5 * window.cols, sy / sw - 0.5 * window.rows);
}

// A 4K body shrunk into the cascade's window is area-averaged first: the body's centre must stay
// at the window's centre (a half-pixel slip of the shrunk patch would move it by a quarter pixel).
TEST(BodyClassifier, AShrunkWindowKeepsTheBodyAtItsCentre) {
  if (!std::filesystem::exists(BodyClassifier::default_cascade_dir() / "haarcascade_fullbody.xml"))
    GTEST_SKIP() << "Kruppa cascades not found at " << BodyClassifier::default_cascade_dir() << " (opencv-data)";
  ClassifierConfig config;
  config.sharpen_gain = 0;  // the window as resampled
  BodyClassifier classifier(BodyClassifier::default_cascade_dir(), config);
  const Eigen::Vector2d centre(1000.3, 999.6);
  cv::Mat image(2000, 2000, CV_8UC3, cv::Scalar(100, 100, 100)), dot(image.size(), CV_32F, cv::Scalar(0));
  for (int r = 980; r < 1020; ++r)
    for (int c = 980; c < 1020; ++c)
      dot.at<float>(r, c) = 150.0f * std::exp(-(std::pow(c - centre.x(), 2) + std::pow(r - centre.y(), 2)) / (2 * 36.0));
  std::vector<cv::Mat> bgr(3);
  for (auto& b : bgr) dot.convertTo(b, CV_8U, 1.0, 100.0);
  cv::merge(bgr, image);
  for (const double body_px : {35.0, 70.0, 140.0}) {  // scale 1, 1/2 (area-averaged), 1/4
    const cv::Mat window = classifier.upright_window(image, centre, body_px, M_PI / 2);
    EXPECT_LT(centroid_offset_px(window), 0.1) << body_px << " px";
  }
  // A body longer than any frame, or not a number, is not classified (and is no crash).
  for (const double body_px : {1e9, std::nan("")})
    EXPECT_FALSE(classifier.classify(image, centre, body_px, M_PI / 2).ran) << body_px;
}

}  // namespace
}  // namespace sar::detection
