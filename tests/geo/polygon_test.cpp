#include <sar/geo/error.hpp>
#include <sar/geo/geojson.hpp>
#include <sar/geo/polygon.hpp>

#include "test_data.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

namespace sar::geo {
namespace {

// Every GeoJSON the fuzzer found a crash with (fuzz/regressions/geojson) is a clear refusal
// naming the file, for the area reader and for the first-position reader alike.
TEST(GeoJson, FuzzerFindingsAreRefusedNamingTheFile) {
  const std::filesystem::path dir = std::filesystem::path(SAR_SOURCE_DIR) / "fuzz/regressions/geojson";
  const LocalFrame frame({58.4, 15.6, 0});
  int files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    ++files;
    const std::string text = sar::test::read_text(entry.path()), name = entry.path().string();
    EXPECT_THROW(
        try { (void)parse_polygon_features(text, name, frame); } catch (const InputError& e) {
          EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
          throw;
        },
        InputError);
    EXPECT_THROW((void)first_position(text, name, 0.0), InputError) << name;
  }
  EXPECT_GE(files, 1);
}

RingNE square(double south_m, double west_m, double side_m) {
  return {{south_m, west_m}, {south_m + side_m, west_m}, {south_m + side_m, west_m + side_m}, {south_m, west_m + side_m}};
}

TEST(Polygon, PointInPolygonWithHole) {
  const Polygon p = make_polygon(square(0, 0, 100), {square(40, 40, 20)});
  EXPECT_TRUE(contains(p, 10, 10));
  EXPECT_FALSE(contains(p, 50, 50));   // in the hole
  EXPECT_TRUE(contains(p, 40, 50));    // on the hole's edge: boundary counts
  EXPECT_TRUE(contains(p, 0, 50));     // on the outer edge
  EXPECT_FALSE(contains(p, -1, 50));   // outside
  EXPECT_NEAR(area_m2(p), 100 * 100 - 20 * 20, 1e-9);
}

TEST(Polygon, EitherOrientationIsCorrected) {
  RingNE ring = square(0, 0, 10);
  std::reverse(ring.begin(), ring.end());
  EXPECT_NEAR(area_m2(make_polygon(ring)), 100.0, 1e-9);
  EXPECT_NEAR(area_m2(make_polygon(square(0, 0, 10))), 100.0, 1e-9);
}

TEST(Polygon, ConcaveLShape) {
  const Polygon l = make_polygon({{0, 0}, {0, 30}, {10, 30}, {10, 10}, {30, 10}, {30, 0}});
  EXPECT_NEAR(area_m2(l), 30 * 10 + 20 * 10, 1e-9);
  EXPECT_TRUE(contains(l, 25, 5));
  EXPECT_FALSE(contains(l, 25, 25));
}

TEST(Polygon, IntersectionAndDifference) {
  const Polygon a = make_polygon(square(0, 0, 10));
  const Polygon b = make_polygon(square(5, 5, 10));
  EXPECT_NEAR(area_m2(intersection(a, b)), 25.0, 1e-9);
  EXPECT_NEAR(area_m2(difference(a, b)), 75.0, 1e-9);
  EXPECT_NEAR(area_m2(union_of(MultiPolygon{a}, b)), 175.0, 1e-9);
  EXPECT_NEAR(area_m2(intersection(a, make_polygon(square(20, 20, 5)))), 0.0, 1e-12);
}

TEST(Polygon, BufferGrowsByTheRoundedBand) {
  const Polygon a = make_polygon(square(0, 0, 10));
  // (a + 2d)^2 minus the four corners' (d^2 - pi d^2 / 4); 256-gon circles under-estimate slightly.
  const double d = 2.0;
  const double expected = 10 * 10 + 4 * 10 * d + M_PI * d * d;
  EXPECT_NEAR(area_m2(buffer(a, d, 256)), expected, 0.01);
  EXPECT_NEAR(area_m2(buffer(a, -2.0)), 6.0 * 6.0, 1e-6);
}

TEST(Polygon, InvalidInputIsRejectedWithTheReason) {
  try {
    (void)make_polygon({{0, 0}, {10, 10}, {0, 10}, {10, 0}}, {}, "area");  // bow-tie
    FAIL() << "self-intersecting polygon accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("area"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("self-intersection"), std::string::npos) << e.what();
  }
  EXPECT_THROW((void)make_polygon({{0, 0}, {1, 1}}), InputError);
  EXPECT_THROW((void)make_polygon({{0, 0}, {1, std::nan("")}, {0, 1}}), InputError);
  // A hole sticking out of its polygon.
  EXPECT_THROW((void)make_polygon(square(0, 0, 10), {square(5, 5, 10)}), InputError);
  // A hole that is its shell again, and one outside: said in words, not in Boost's segment ids.
  for (const auto& [hole, why] : {std::pair{square(0, 0, 10), "a hole that is the outer ring again"},
                                  std::pair{square(20, 20, 2), "a hole lies outside its outer ring"}}) {
    try {
      (void)make_polygon(square(0, 0, 10), {hole}, "zone");
      FAIL() << why << ": accepted";
    } catch (const InputError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find(why), std::string::npos) << what;
      EXPECT_EQ(what.find("segment"), std::string::npos) << what;
      EXPECT_EQ(what.find("method"), std::string::npos) << what;
    }
  }
}

TEST(Polygon, BoundingBoxAndRing) {
  const Polygon p = make_polygon(square(-5, 3, 4));
  const Box box = bounding_box(p);
  EXPECT_DOUBLE_EQ(box.min_corner().x(), 3);   // east
  EXPECT_DOUBLE_EQ(box.min_corner().y(), -5);  // north
  EXPECT_DOUBLE_EQ(box.max_corner().x(), 7);
  EXPECT_EQ(outer_ring_ne(p).size(), 4u);
}

}  // namespace
}  // namespace sar::geo
