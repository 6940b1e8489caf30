// The paper's saliency-map rules on hand-built sequences at 25 Hz.
#include <sar/detection/saliency.hpp>

#include "test_data.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace sar::detection {
namespace {

constexpr double kDt = 1.0 / 25.0;
const geo::Geodetic kOrigin{55.7, 13.4, 60.0};

geo::Polygon square(double north, double east, double half) {
  return geo::make_polygon(
      {{north - half, east - half}, {north + half, east - half}, {north + half, east + half}, {north - half, east + half}});
}

struct Fixture {
  std::filesystem::path dir = sar::test::scratch_dir("saliency");
  db::Database db = db::Database::open(dir / "map.sqlite", kOrigin);
  SaliencyMap map{db, db.add_flight("uav1", "test", 0)};
  double t = 0;

  // `seconds` of frames with the body at (n, e) in view; classified as body for the first `body_s`.
  void observe(double seconds, double body_s, double n = 0, double e = 0) {
    const int frames = static_cast<int>(std::lround(seconds / kDt));
    const int body_frames = static_cast<int>(std::lround(body_s / kDt));
    for (int k = 0; k < frames; ++k, t += kDt) map.update(t, square(0, 0, 25), {{n, e, k < body_frames}});
  }
  // `seconds` of frames looking elsewhere (the next strip), nothing seen.
  void away(double seconds) {
    const int frames = static_cast<int>(std::lround(seconds / kDt));
    for (int k = 0; k < frames; ++k, t += kDt) map.update(t, square(500, 0, 25), {});
  }
};

TEST(Saliency, Seen6sClassified4sIsConfirmed) {
  Fixture f;
  f.observe(6.0, 4.0);
  const auto all = f.db.locations();
  ASSERT_EQ(all.size(), 1u);
  EXPECT_NEAR(all[0].t_frame_s, 6.0, 0.05);
  EXPECT_NEAR(all[0].t_body_s, 4.0, 0.05);
  EXPECT_EQ(all[0].status, sar::db::LocationStatus::confirmed);
  EXPECT_EQ(all[0].n_obs, 150);
}

TEST(Saliency, Seen4sClassified4sIsNotYet) {
  Fixture f;
  f.observe(4.0, 4.0);
  const auto all = f.db.locations();
  ASSERT_EQ(all.size(), 1u);
  EXPECT_NEAR(all[0].p_body(), 1.0, 1e-9);
  EXPECT_EQ(all[0].status, sar::db::LocationStatus::candidate);
}

TEST(Saliency, Classified2Of6sIsNotConfirmed) {
  Fixture f;
  f.observe(6.0, 2.0);
  const auto all = f.db.locations();
  ASSERT_EQ(all.size(), 1u);
  EXPECT_NEAR(all[0].p_body(), 1.0 / 3.0, 0.01);
  EXPECT_EQ(all[0].status, sar::db::LocationStatus::rejected);
}

// A body confirmed on one pass (and announced) stays confirmed when the next pass sees it without
// classifying it; the same frames in one look are judged whole.
TEST(Saliency, ALookThatPassedAloneKeepsTheBodyConfirmed) {
  Fixture f;
  f.observe(6.0, 6.0);
  f.away(30.0);
  f.observe(10.0, 0.0);
  auto all = f.db.locations();
  ASSERT_EQ(all.size(), 1u);
  EXPECT_NEAR(all[0].p_body(), 6.0 / 16.0, 0.01);
  EXPECT_TRUE(all[0].look_confirmed);
  EXPECT_EQ(all[0].status, sar::db::LocationStatus::confirmed);

  // Classified 2 s of 4 s, then 10 s unclassified after 3 s away (shorter than look_gap_s: the
  // same look, 0.4 at 5 s) or 30 s away (two looks): no look passed, rejected.
  for (const double away_s : {3.0, 30.0}) {
    Fixture g;
    g.observe(4.0, 2.0);
    g.away(away_s);
    g.observe(10.0, 0.0);
    all = g.db.locations();
    ASSERT_EQ(all.size(), 1u);
    EXPECT_NEAR(all[0].look_t_frame_s, away_s < 5.0 ? all[0].t_frame_s : 10.0, 0.05) << away_s;
    EXPECT_FALSE(all[0].look_confirmed) << away_s;
    EXPECT_EQ(all[0].status, sar::db::LocationStatus::rejected) << away_s;
  }
}

// A later look that passes alone confirms a location its first look left unclassified, and the
// frame that does it reports it.
TEST(Saliency, ALaterLookThatPassesAloneConfirms) {
  Fixture f;
  f.observe(10.0, 0.0);
  EXPECT_EQ(f.db.locations()[0].status, sar::db::LocationStatus::rejected);
  f.away(30.0);
  bool reported = false;
  for (int k = 0; k < 150 && !reported; ++k, f.t += kDt) {
    const SaliencyUpdate u = f.map.update(f.t, square(0, 0, 25), {{0, 0, true}});
    reported = !u.newly_confirmed.empty();
  }
  EXPECT_TRUE(reported);
  const auto l = f.db.locations()[0];
  EXPECT_LT(l.p_body(), 0.5);
  EXPECT_GT(l.look_t_frame_s, 5.0);
  EXPECT_EQ(l.status, sar::db::LocationStatus::confirmed);
}

TEST(Saliency, ConfirmationIsReportedOnce) {
  Fixture f;
  int confirmations = 0;
  for (int k = 0; k < 200; ++k, f.t += kDt)
    confirmations += static_cast<int>(f.map.update(f.t, square(0, 0, 25), {{1, 1, true}}).newly_confirmed.size());
  EXPECT_EQ(confirmations, 1);
}

TEST(Saliency, ObservationsMergeWithin3mAndNotBeyond) {
  Fixture f;
  f.map.update(0.0, square(0, 0, 25), {{0, 0, true}});
  f.map.update(kDt, square(0, 0, 25), {{2.9, 0, true}});
  EXPECT_EQ(f.db.locations().size(), 1u);
  const auto merged = f.db.locations()[0];
  EXPECT_NEAR(merged.north_m, 1.45, 1e-9);  // the running mean
  EXPECT_EQ(merged.n_obs, 2);

  Fixture g;
  g.map.update(0.0, square(0, 0, 25), {{0, 0, true}});
  g.map.update(kDt, square(0, 0, 25), {{0, 3.1, true}});
  EXPECT_EQ(g.db.locations().size(), 2u);
}

TEST(Saliency, CandidateInsideAnExcludedRegionNeverBecomesALocation) {
  Fixture f;
  nlohmann::json ring = nlohmann::json::array();
  for (const auto& [n, e] : std::vector<std::pair<double, double>>{{5, 5}, {5, 15}, {15, 15}, {15, 5}, {5, 5}}) {
    const auto g = f.db.frame().to_geodetic({n, e, 0});
    ring.push_back({g.lon_deg, g.lat_deg});
  }
  const nlohmann::json fc = {{"type", "FeatureCollection"},
                             {"features",
                              {{{"type", "Feature"},
                                {"properties", {{"kind", "water"}}},
                                {"geometry", {{"type", "Polygon"}, {"coordinates", {ring}}}}}}}};
  f.db.import_excluded_regions(fc.dump(), "pond.geojson");
  int dropped = 0;
  for (int k = 0; k < 200; ++k, f.t += kDt)
    dropped += f.map.update(f.t, square(0, 0, 25), {{10, 10, true}, {-10, -10, true}}).dropped_excluded;
  EXPECT_EQ(dropped, 200);
  const auto all = f.db.locations();
  ASSERT_EQ(all.size(), 1u);  // only the one outside the pond
  EXPECT_NEAR(all[0].north_m, -10, 1e-9);
  EXPECT_EQ(f.db.query_int("SELECT sum(dropped_excluded) FROM frames"), 200);
}

TEST(Saliency, LocationOutsideTheFootprintGainsNoFrameTime) {
  Fixture f;
  f.map.update(0.0, square(0, 0, 25), {{0, 0, true}});
  const double before = f.db.locations()[0].t_frame_s;
  // The camera looks 100 m away for 2 s.
  for (int k = 1; k <= 50; ++k) f.map.update(k * kDt, square(100, 0, 25), {});
  EXPECT_DOUBLE_EQ(f.db.locations()[0].t_frame_s, before);
  // Back in view: it gains again.
  f.map.update(51 * kDt, square(0, 0, 25), {});
  EXPECT_NEAR(f.db.locations()[0].t_frame_s, before + kDt, 1e-9);
}

// The inset footprint leaves a rim where a body between two scan lines is still seen: each frame
// that sees it credits one dt of T_frame (and of T_body when classified), however many of the
// frame's candidates it takes, so it can gain the time to be confirmed.
TEST(Saliency, ALocationSeenOutsideTheFootprintGainsTheFramesThatSawIt) {
  Fixture f;
  // The footprint lies 100 m away; the location is seen twice per frame for 6 s, classified 4 s.
  const int frames = static_cast<int>(std::lround(6.0 / kDt));
  for (int k = 0; k < frames; ++k)
    f.map.update(k * kDt, square(100, 0, 25), {{0, 0, k < 100}, {0.5, 0, k < 100}});
  ASSERT_EQ(f.db.locations().size(), 1u);
  const auto l = f.db.locations()[0];
  EXPECT_NEAR(l.t_frame_s, f.map.config().first_frame_dt_s + (frames - 1) * kDt, 1e-9);
  EXPECT_NEAR(l.t_body_s, f.map.config().first_frame_dt_s + 99 * kDt, 1e-9);
  EXPECT_EQ(l.status, sar::db::LocationStatus::confirmed);
}

TEST(Saliency, GapsAreCappedAndBackwardsTimeCreditsNothing) {
  Fixture f;
  f.map.update(0.0, square(0, 0, 25), {{0, 0, true}});
  const auto gap = f.map.update(10.0, square(0, 0, 25), {});  // a 10 s dropout
  EXPECT_DOUBLE_EQ(gap.dt_s, f.map.config().max_gap_s);
  const auto back = f.map.update(9.0, square(0, 0, 25), {});
  EXPECT_DOUBLE_EQ(back.dt_s, 0.0);
}

TEST(Saliency, ObservationRetentionIsBounded) {
  Fixture f;
  f.observe(20.0, 20.0);  // 500 observations of one location
  // Trimmed to the newest 200 at every 32nd observation: 480 -> 200, then 20 more.
  EXPECT_EQ(f.db.count_rows("observations"), 220);
  EXPECT_EQ(f.db.locations()[0].n_obs, 500);  // the statistics keep everything
}

}  // namespace
}  // namespace sar::detection
