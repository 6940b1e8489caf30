#include <sar/db/database.hpp>
#include <sar/geo/error.hpp>

#include "test_data.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>

namespace sar::db {
namespace {

const geo::Geodetic kOrigin{55.7, 13.4, 60.0};

// A square ring around (north, east) of side 2*half metres, as [lon, lat] positions.
nlohmann::json ring(const geo::LocalFrame& f, double north, double east, double half, bool reverse = false) {
  std::vector<std::pair<double, double>> ne = {
      {north - half, east - half}, {north - half, east + half}, {north + half, east + half}, {north + half, east - half}};
  if (reverse) std::reverse(ne.begin(), ne.end());
  nlohmann::json r = nlohmann::json::array();
  for (const auto& [n, e] : ne) {
    const geo::Geodetic g = f.to_geodetic({n, e, 0});
    r.push_back({g.lon_deg, g.lat_deg});
  }
  r.push_back(r.front());
  return r;
}

nlohmann::json feature(const nlohmann::json& geometry, const std::string& kind) {
  return {{"type", "Feature"}, {"properties", {{"kind", kind}}}, {"geometry", geometry}};
}

nlohmann::json collection(std::vector<nlohmann::json> features) {
  return {{"type", "FeatureCollection"}, {"features", features}};
}

TEST(ExcludedRegions, PolygonWithHoleAndMultiPolygon) {
  const auto dir = sar::test::scratch_dir("regions");
  Database db = Database::open(dir / "map.sqlite", kOrigin);
  const geo::LocalFrame& f = db.frame();
  const auto lake = feature({{"type", "Polygon"}, {"coordinates", {ring(f, 0, 0, 20), ring(f, 0, 0, 5, true)}}}, "water");
  const auto roofs = feature(
      {{"type", "MultiPolygon"}, {"coordinates", {{ring(f, 100, 0, 5)}, {ring(f, 100, 50, 5)}}}}, "building");
  EXPECT_EQ(db.import_excluded_regions(collection({lake, roofs}).dump(), "regions.geojson").imported, 2);
  EXPECT_EQ(db.excluded_region_count(), 2);
  // Again (a resumed flight imports its mission's regions once more), and with a new one: only
  // that one is stored; the same shape under another kind is another region.
  const auto pond = feature({{"type", "Polygon"}, {"coordinates", {ring(f, -100, 0, 5)}}}, "water");
  const auto pond_as_road = feature({{"type", "Polygon"}, {"coordinates", {ring(f, -100, 0, 5)}}}, "road");
  const Database::RegionImport twice = db.import_excluded_regions(collection({lake, roofs, pond, pond}).dump(), "r2.geojson");
  EXPECT_EQ(twice.imported, 1);
  EXPECT_EQ(twice.already_stored, 3);
  EXPECT_EQ(db.import_excluded_regions(collection({pond_as_road}).dump(), "r3.geojson").imported, 1);
  EXPECT_EQ(db.excluded_region_count(), 4);
  // The pond drawn again from its third vertex, and the other way round: the region stored.
  nlohmann::json redrawn = ring(f, -100, 0, 5);
  nlohmann::json from_third = redrawn;
  from_third.erase(from_third.end() - 1);  // the closing vertex
  std::rotate(from_third.begin(), from_third.begin() + 2, from_third.end());
  from_third.push_back(from_third.front());
  const nlohmann::json reversed = ring(f, -100, 0, 5, true);
  const Database::RegionImport redrawn_import = db.import_excluded_regions(
      collection({feature({{"type", "Polygon"}, {"coordinates", {from_third}}}, "water"),
                  feature({{"type", "Polygon"}, {"coordinates", {reversed}}}, "water")})
          .dump(),
      "r4.geojson");
  EXPECT_EQ(redrawn_import.imported, 0);
  EXPECT_EQ(redrawn_import.already_stored, 2);
  EXPECT_EQ(db.excluded_region_count(), 4);
  EXPECT_EQ(db.count_rows("excluded_regions_rtree"), 4);
  EXPECT_TRUE(db.is_excluded(10, 10));     // in the lake
  EXPECT_FALSE(db.is_excluded(0, 0));      // on the island (the hole)
  EXPECT_FALSE(db.is_excluded(30, 0));     // outside
  EXPECT_TRUE(db.is_excluded(100, 50));    // second roof
  EXPECT_FALSE(db.is_excluded(100, 25));   // between the roofs
  EXPECT_EQ(db.query_text("SELECT kind FROM excluded_regions WHERE id = 2"), "building");
  EXPECT_NEAR(db.query_int("SELECT CAST(area_m2 AS INTEGER) FROM excluded_regions WHERE id = 1"), 40 * 40 - 10 * 10, 2);
  // Survives reopening.
  Database again = Database::open_existing(dir / "map.sqlite");
  EXPECT_TRUE(again.is_excluded(10, 10));
}

struct BadCase {
  const char* name;
  std::function<nlohmann::json(const geo::LocalFrame&)> geometry;
  const char* reason;
};

void PrintTo(const BadCase& c, std::ostream* os) { *os << c.name; }

class BadGeojson : public ::testing::TestWithParam<BadCase> {};

TEST_P(BadGeojson, NamesTheFeatureAndImportsNothing) {
  const auto dir = sar::test::scratch_dir("regions-bad");
  Database db = Database::open(dir / "map.sqlite", kOrigin);
  const BadCase& c = GetParam();
  const auto good = feature({{"type", "Polygon"}, {"coordinates", {ring(db.frame(), 0, 0, 10)}}}, "road");
  const auto bad = feature(c.geometry(db.frame()), "custom");
  try {
    db.import_excluded_regions(collection({good, good, bad}).dump(), "area.geojson");
    FAIL() << c.name << " accepted";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("area.geojson: feature 2"), std::string::npos) << m;
    EXPECT_NE(m.find(c.reason), std::string::npos) << m;
  }
  EXPECT_EQ(db.excluded_region_count(), 0);
  EXPECT_EQ(db.count_rows("excluded_regions"), 0);
  EXPECT_FALSE(db.is_excluded(0, 0));
}

INSTANTIATE_TEST_SUITE_P(
    Cases, BadGeojson,
    ::testing::Values(
        BadCase{"unclosed",
                [](const geo::LocalFrame& f) {
                  auto r = ring(f, 0, 0, 10);
                  r.erase(r.size() - 1);
                  return nlohmann::json{{"type", "Polygon"}, {"coordinates", {r}}};
                },
                "not closed"},
        BadCase{"two points",
                [](const geo::LocalFrame& f) {
                  auto r = ring(f, 0, 0, 10);
                  nlohmann::json t = {r[0], r[1], r[0], r[1], r[0]};
                  return nlohmann::json{{"type", "Polygon"}, {"coordinates", {t}}};
                },
                "fewer than 3 distinct points"},
        BadCase{"bow-tie",
                [](const geo::LocalFrame& f) {
                  auto r = ring(f, 0, 0, 10);
                  std::swap(r[1], r[2]);
                  return nlohmann::json{{"type", "Polygon"}, {"coordinates", {r}}};
                },
                "self-intersection"},
        BadCase{"infinite",
                [](const geo::LocalFrame& f) {
                  auto r = ring(f, 0, 0, 10);
                  r[1][0] = std::numeric_limits<double>::infinity();
                  return nlohmann::json{{"type", "Polygon"}, {"coordinates", {r}}};
                },
                "not [lon, lat]"},
        BadCase{"latitude 95",
                [](const geo::LocalFrame& f) {
                  auto r = ring(f, 0, 0, 10);
                  r[2][1] = 95.0;
                  return nlohmann::json{{"type", "Polygon"}, {"coordinates", {r}}};
                },
                "out of range"},
        BadCase{"a line",
                [](const geo::LocalFrame& f) {
                  return nlohmann::json{{"type", "LineString"}, {"coordinates", ring(f, 0, 0, 10)}};
                },
                "not Polygon or MultiPolygon"}),
    [](const auto& info) {
      std::string n = info.param.name;
      std::replace_if(n.begin(), n.end(), [](char ch) { return !std::isalnum(static_cast<unsigned char>(ch)); }, '_');
      return n;
    });

TEST(ExcludedRegions, NotJsonOrNotACollection) {
  const auto dir = sar::test::scratch_dir("regions-notjson");
  Database db = Database::open(dir / "map.sqlite", kOrigin);
  EXPECT_THROW(db.import_excluded_regions("{not json", "x.geojson"), InputError);
  EXPECT_THROW(db.import_excluded_regions(R"({"type": "Feature"})", "x.geojson"), InputError);
  EXPECT_THROW(db.import_excluded_regions_file(dir / "absent.geojson"), InputError);
}

}  // namespace
}  // namespace sar::db
