#include <sar/db/database.hpp>
#include <sar/geo/error.hpp>

#include "test_data.hpp"

#include <gtest/gtest.h>
#include <sqlite3.h>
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
  // The pond drawn again from each vertex, and the other way round: the region stored; so too a
  // pool 450 m from the origin (where Boost.Geometry's equals called such rings unequal).
  const auto pool = feature({{"type", "Polygon"}, {"coordinates", {ring(f, -330, -310, 5)}}}, "water");
  EXPECT_EQ(db.import_excluded_regions(collection({pool}).dump(), "pool.geojson").imported, 1);
  for (const auto& [north, east] : {std::pair{-100.0, 0.0}, std::pair{-330.0, -310.0}}) {
    std::vector<nlohmann::json> drawn{feature({{"type", "Polygon"}, {"coordinates", {ring(f, north, east, 5, true)}}}, "water")};
    for (int start = 1; start < 4; ++start) {
      nlohmann::json r = ring(f, north, east, 5);
      r.erase(r.end() - 1);  // the closing vertex
      std::rotate(r.begin(), r.begin() + start, r.end());
      r.push_back(r.front());
      drawn.push_back(feature({{"type", "Polygon"}, {"coordinates", {r}}}, "water"));
    }
    const Database::RegionImport redrawn = db.import_excluded_regions(collection(drawn).dump(), "r4.geojson");
    EXPECT_EQ(redrawn.imported, 0) << north;
    EXPECT_EQ(redrawn.already_stored, 4) << north;
  }
  // One vertex moved a millimetre is another region.
  nlohmann::json moved = ring(f, -330, -310, 5);
  moved[1][0] = moved[1][0].get<double>() + 1.6e-8;
  EXPECT_EQ(db.import_excluded_regions(
                collection({feature({{"type", "Polygon"}, {"coordinates", {moved}}}, "water")}).dump(), "r5.geojson")
                .imported,
            1);
  EXPECT_EQ(db.excluded_region_count(), 6);
  EXPECT_EQ(db.count_rows("excluded_regions_rtree"), 6);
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

// The merged map holds every region of every input once, with its kind and name, whatever ids the
// inputs gave them (one deleted leaves a gap).
TEST(ExcludedRegions, MergeKeepsEveryRegionWithItsName) {
  const auto dir = sar::test::scratch_dir("regions-merge");
  const auto named = [](nlohmann::json f, const std::string& name) {
    f["properties"]["name"] = name;
    return f;
  };
  for (const char* map : {"a.sqlite", "b.sqlite"}) {
    Database db = Database::open(dir / map, kOrigin);
    const geo::LocalFrame& f = db.frame();
    db.import_excluded_regions(
        collection({named(feature({{"type", "Polygon"}, {"coordinates", {ring(f, 0, 0, 5)}}}, "water"), "pond"),
                    named(feature({{"type", "Polygon"}, {"coordinates", {ring(f, 50, 0, 5)}}}, "building"), "barn"),
                    named(feature({{"type", "Polygon"}, {"coordinates", {ring(f, 90, 0, 5)}}}, "road"), "road 13")})
            .dump(),
        map);
  }
  sqlite3* h = nullptr;
  ASSERT_EQ(sqlite3_open((dir / "a.sqlite").c_str(), &h), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(h, "DELETE FROM excluded_regions WHERE id = 2; DELETE FROM excluded_regions_rtree WHERE id = 2",
                         nullptr, nullptr, nullptr),
            SQLITE_OK);
  sqlite3_close(h);
  ASSERT_EQ(merge_maps({dir / "a.sqlite", dir / "b.sqlite"}, dir / "merged.sqlite", SaliencyRule{}), 0);
  Database m = Database::open_existing(dir / "merged.sqlite");
  EXPECT_EQ(m.excluded_region_count(), 3);
  EXPECT_EQ(m.query_text("SELECT group_concat(name, ',') FROM (SELECT name FROM excluded_regions ORDER BY name)"),
            "barn,pond,road 13");
  EXPECT_TRUE(m.is_excluded(90, 0));  // a's road 13, after the gap
}

}  // namespace
}  // namespace sar::db
