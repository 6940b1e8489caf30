// The walkers cut out of vtest.avi: `accept` runs beside the decoding (sim/pedestrians.hpp), and
// that must not change which crops come out, their order, or what happens when it throws.
#include <gtest/gtest.h>

#include <sar/geo/error.hpp>
#include <sar/sim/pedestrians.hpp>

#include <opencv2/core.hpp>

#include <string>
#include <vector>

using namespace sar;

namespace {

bool same(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && cv::norm(a, b, cv::NORM_INF) == 0;
}

class Walkers : public ::testing::Test {
 protected:
  void SetUp() override {
    video_ = sim::vtest_avi();
    if (!video_) GTEST_SKIP() << "vtest.avi not found (opencv-doc; scripts/setup unpacks it into .cache/)";
  }
  std::optional<std::filesystem::path> video_;
};

TEST_F(Walkers, AcceptSeesEveryWalkerInOrderAndKeepsOnlyWhatItTakes) {
  const auto all = sim::pedestrian_crops(*video_, 0, 300, 60);
  ASSERT_GE(all.size(), 10u);
  std::vector<int> asked;
  const auto every_other = sim::pedestrian_crops(*video_, 0, 300, 60, [&](const cv::Mat& bgr) {
    asked.push_back(bgr.rows);
    return asked.size() % 2 == 1;
  });
  ASSERT_EQ(asked.size(), all.size());
  ASSERT_EQ(every_other.size(), (all.size() + 1) / 2);
  for (std::size_t k = 0; k < all.size(); ++k) EXPECT_EQ(asked[k], all[k].bgr.rows) << k;
  for (std::size_t k = 0; k < every_other.size(); ++k) {
    const auto& want = all[2 * k];
    EXPECT_EQ(every_other[k].frame, want.frame) << k;
    EXPECT_TRUE(same(every_other[k].bgr, want.bgr)) << k;
    EXPECT_TRUE(same(every_other[k].mask, want.mask)) << k;
  }
}

TEST_F(Walkers, WhatAcceptThrowsReachesTheCaller) {
  int asked = 0;
  try {
    (void)sim::pedestrian_crops(*video_, 0, 300, 60, [&](const cv::Mat&) -> bool {
      if (++asked == 3) throw InputError("cascade broke on the third walker");
      return true;
    });
    FAIL() << "no exception";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "cascade broke on the third walker");
  }
  EXPECT_EQ(asked, 3);  // not asked again after it threw
}

}  // namespace
