// Polygons from the tools operators draw in (KML, QGroundControl .plan), and back.
#include <sar/geo/error.hpp>
#include <sar/geo/geodesy.hpp>
#include <sar/geo/geojson.hpp>
#include <sar/geo/polygon_file.hpp>

#include "test_data.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include <sys/stat.h>
#include <string>

namespace sar::geo {
namespace {

const LocalFrame kFrame(Geodetic{55.703, 13.405, 60.0});

std::string source_file(const char* name) { return read_text_file(std::filesystem::path(SAR_SOURCE_DIR) / name); }

MultiPolygon shapes_of(const std::vector<PolygonFeature>& features) {
  MultiPolygon all;
  for (const auto& f : features) all.insert(all.end(), f.shape.begin(), f.shape.end());
  return all;
}

std::string refusal(const std::string& text, const std::string& source = "drawn.kml") {
  try {
    (void)parse_polygon_features(text, source, kFrame);
  } catch (const InputError& e) {
    return e.what();
  }
  ADD_FAILURE() << "accepted: " << text.substr(0, 200);
  return {};
}

// The paper mission's search area as Google Earth and QGroundControl save it (clockwise, a
// Point placemark and styles beside it; an open [lat, lon] survey polygon) is the GeoJSON's.
TEST(PolygonFile, GoogleEarthAndQGroundControlFilesGiveTheGeoJsonsArea) {
  const MultiPolygon geojson = shapes_of(parse_polygon_features(source_file("data/missions/paper-area.geojson"), "geojson", kFrame));
  ASSERT_EQ(geojson.size(), 1u);
  const double area = area_m2(geojson);
  EXPECT_NEAR(area, 290.0 * 185.0, 0.05 * area);
  for (const char* file : {"data/missions/paper-area.kml", "data/missions/paper-area.plan"}) {
    const auto features = parse_polygon_features(source_file(file), file, kFrame);
    const SearchAreaPolygons s = search_area_of(features, file);
    ASSERT_EQ(s.area.size(), 1u) << file;
    EXPECT_TRUE(s.no_fly.empty()) << file;
    MultiPolygon difference;
    boost::geometry::sym_difference(s.area, geojson, difference);
    EXPECT_LT(area_m2(difference), 0.01) << file;  // the same polygon, not just the same area
  }
}

TEST(PolygonFile, KmlPlacemarksGiveNamesKindsHolesAndMultiGeometry) {
  const std::string kml = R"(<?xml version="1.0" encoding="UTF-8"?>
<kml xmlns="http://www.opengis.net/kml/2.2"><Document><Folder>
 <Placemark><name>Sector A</name><Polygon>
  <outerBoundaryIs><LinearRing><coordinates>13.405,55.703,0 13.408,55.703,0 13.408,55.705,0 13.405,55.705,0 13.405,55.703,0</coordinates></LinearRing></outerBoundaryIs>
  <innerBoundaryIs><LinearRing><coordinates>13.406,55.7035 13.406,55.704 13.407,55.704 13.407,55.7035</coordinates></LinearRing></innerBoundaryIs>
 </Polygon></Placemark>
 <Placemark><name>No-fly: radio mast</name><Polygon><outerBoundaryIs><LinearRing>
  <coordinates>13.4052,55.7032 13.4054,55.7032 13.4054,55.7034 13.4052,55.7032</coordinates></LinearRing></outerBoundaryIs></Polygon></Placemark>
 <Placemark><name>Ponds</name><ExtendedData><Data name="kind"><value>water</value></Data></ExtendedData>
  <MultiGeometry>
   <kml:Polygon xmlns:kml="http://www.opengis.net/kml/2.2"><kml:outerBoundaryIs><kml:LinearRing><kml:coordinates>13.4075,55.7045 13.4078,55.7045 13.4078,55.7047 13.4075,55.7045</kml:coordinates></kml:LinearRing></kml:outerBoundaryIs></kml:Polygon>
   <MultiGeometry><Polygon><outerBoundaryIs><LinearRing><coordinates>13.4061,55.7046 13.4063,55.7046 13.4063,55.7048 13.4061,55.7046</coordinates></LinearRing></outerBoundaryIs></Polygon></MultiGeometry>
  </MultiGeometry></Placemark>
 <Placemark><name>Base</name><Point><coordinates>13.404,55.703,0</coordinates></Point></Placemark>
</Folder></Document></kml>)";
  const auto features = parse_polygon_features(kml, "drawn.kml", kFrame);
  ASSERT_EQ(features.size(), 3u);
  EXPECT_EQ(features[0].properties["name"], "Sector A");
  EXPECT_EQ(kind_of(features[0]), "");
  ASSERT_EQ(features[0].shape.size(), 1u);
  EXPECT_EQ(features[0].shape[0].inners().size(), 1u);  // the hole, left open in the file
  EXPECT_EQ(kind_of(features[1]), kNoFlyKind);          // from its name
  EXPECT_EQ(kind_of(features[2]), "water");             // from ExtendedData
  EXPECT_EQ(features[2].shape.size(), 2u);              // nested MultiGeometry, prefixed names
  // One file with the area and what is excluded from it: kinds tell them apart.
  const SearchAreaPolygons s = search_area_of(features, "drawn.kml");
  EXPECT_NEAR(area_m2(s.area), area_m2(features[0].shape), 1e-6);  // Sector A with its hole
  EXPECT_NEAR(area_m2(features[0].shape), 38498.0, 0.005 * 38498.0);  // 0.003 x 0.002 deg less the hole
  ASSERT_EQ(s.excluded.size(), 2u);
  EXPECT_EQ(s.no_fly.size(), 1u);
}

TEST(PolygonFile, APlansGeofenceCutsTheSurveyAndAddsNoFlyZones) {
  // A 400 m x 300 m survey, an inclusion fence over its western half, an exclusion circle of 30 m.
  const Geodetic sw = kFrame.to_geodetic({0, 0, 0}), ne = kFrame.to_geodetic({300, 400, 0}),
                 mid = kFrame.to_geodetic({300, 200, 0}), centre = kFrame.to_geodetic({150, 100, 0});
  nlohmann::json plan = nlohmann::json::parse(R"({"fileType": "Plan", "version": 1, "groundStation": "QGroundControl",
    "mission": {"version": 2, "plannedHomePosition": [0, 0, 60], "items": [
      {"type": "SimpleItem", "command": 22, "params": [0, 0, 0, null, 0, 0, 40]},
      {"type": "ComplexItem", "complexItemType": "survey", "version": 5, "polygon": []}]},
    "geoFence": {"version": 2, "polygons": [{"inclusion": true, "version": 1, "polygon": []}],
      "circles": [{"inclusion": false, "version": 1, "circle": {"center": [0, 0], "radius": 30}}]},
    "rallyPoints": {"version": 2, "points": []}})");
  plan["mission"]["items"][1]["polygon"] = {
      {sw.lat_deg, sw.lon_deg}, {ne.lat_deg, sw.lon_deg}, {ne.lat_deg, ne.lon_deg}, {sw.lat_deg, ne.lon_deg}};
  plan["geoFence"]["polygons"][0]["polygon"] = {{sw.lat_deg - 1e-4, sw.lon_deg - 1e-4}, {mid.lat_deg + 1e-4, sw.lon_deg - 1e-4},
                                                {mid.lat_deg + 1e-4, mid.lon_deg}, {sw.lat_deg - 1e-4, mid.lon_deg}};
  plan["geoFence"]["circles"][0]["circle"]["center"] = {centre.lat_deg, centre.lon_deg};
  const auto features = parse_polygon_features(plan.dump(), "survey.plan", kFrame);
  ASSERT_EQ(features.size(), 3u);
  const SearchAreaPolygons s = search_area_of(features, "survey.plan");
  EXPECT_NEAR(area_m2(s.area), 200.0 * 300.0, 0.01 * 200 * 300);
  EXPECT_NEAR(area_m2(s.no_fly), M_PI * 30 * 30, 0.005 * M_PI * 30 * 30);
  EXPECT_TRUE(contains(s.no_fly, 150, 100));
  // As excluded regions, only the exclusion counts.
  int exclusions = 0;
  for (const auto& f : features) exclusions += is_exclusion(f);
  EXPECT_EQ(exclusions, 1);
}

// What the project writes reads back as the same polygons: KML with holes and kinds, and a
// .plan's geofence.
TEST(PolygonFile, TheProjectsKmlAndPlanFencesReadBackToTheSamePolygons) {
  const Polygon area = make_polygon({{0, 0}, {0, 400}, {300, 400}, {300, 0}, {0, 0}}, {{{100, 100}, {200, 100}, {200, 150}, {100, 100}}});
  const Polygon pond = make_polygon({{320, 300}, {340, 330}, {310, 350}, {320, 300}});  // north of the area
  const std::string kml = kml_of({{"area & <sector>", "", {area}}, {"pond", "water", {pond}}}, kFrame, "round trip");
  const auto back = parse_polygon_features(kml, "back.kml", kFrame);
  ASSERT_EQ(back.size(), 2u);
  EXPECT_EQ(back[0].properties["name"], "area & <sector>");
  EXPECT_EQ(kind_of(back[1]), "water");
  for (const auto& [written, read] : {std::pair{MultiPolygon{area}, back[0].shape}, std::pair{MultiPolygon{pond}, back[1].shape}}) {
    MultiPolygon difference;
    boost::geometry::sym_difference(written, read, difference);
    EXPECT_LT(area_m2(difference), boost::geometry::perimeter(written) * 0.01);  // 1 cm of rounding at most
    EXPECT_EQ(read[0].inners().size(), written[0].inners().size());
  }
  const nlohmann::json plan = {{"fileType", "Plan"}, {"geoFence", qgc_geofence({pond, area}, kFrame)}};
  const auto fences = parse_polygon_features(plan.dump(), "back.plan", kFrame);
  ASSERT_EQ(fences.size(), 2u);
  const SearchAreaPolygons s = search_area_of({fences[0], fences[1], back[0]}, "back.plan");
  EXPECT_NEAR(area_m2(s.no_fly), area_m2(pond) + area_m2(make_polygon(outer_ring_ne(area))), 1.0);
}

// An area drawn as thousands of placemarks (a grid of overlapping tiles) is their union, as a
// balanced tree of unions rather than one growing union.
TEST(PolygonFile, ThousandsOfPlacemarksUnionToTheirArea) {
  std::vector<NamedShape> tiles;
  for (int row = 0; row < 50; ++row)
    for (int col = 0; col < 60; ++col) {  // 10 m tiles every 5 m east: each row is 305 m x 10 m
      const double n = 12.0 * row, e = 5.0 * col;
      tiles.push_back({"tile", "", {make_polygon({{n, e}, {n, e + 10}, {n + 10, e + 10}, {n + 10, e}, {n, e}})}});
    }
  const std::string kml = kml_of(tiles, kFrame, "tiles");
  const SearchAreaPolygons s = search_area_of(parse_polygon_features(kml, "tiles.kml", kFrame), "tiles.kml");
  EXPECT_EQ(s.area.size(), 50u);
  EXPECT_NEAR(area_m2(s.area), 50 * 305.0 * 10.0, 50 * 305.0 * 10.0 * 1e-4);
}

// A kind of the operator's own in an area file is area, as area files were always read: only
// the excluded regions' kinds and a plan's inclusion fences mean something else.
TEST(PolygonFile, AnAreaFileWithAKindOfItsOwnIsArea) {
  const Polygon a = make_polygon({{0, 0}, {0, 50}, {50, 50}, {50, 0}, {0, 0}});
  const Polygon b = make_polygon({{0, 100}, {0, 150}, {50, 150}, {50, 100}, {0, 100}});
  const Polygon pond = make_polygon({{10, 10}, {10, 20}, {20, 20}, {20, 10}, {10, 10}});
  const auto features = parse_polygon_features(
      kml_of({{"sector A", "", {a}}, {"sector B", "sector", {b}}, {"pond", "water", {pond}}}, kFrame, "k"), "k.kml", kFrame);
  const SearchAreaPolygons s = search_area_of(features, "k.kml");
  EXPECT_NEAR(area_m2(s.area), 2 * 2500.0, 1.0);
  ASSERT_EQ(s.excluded.size(), 1u);
  EXPECT_EQ(kind_of(s.excluded[0]), "water");
}

// A kind that is not a name would read as no kind (area, or a custom region): refused, naming the
// feature; null, what QGIS writes for an empty field, is no kind.
TEST(PolygonFile, AKindThatIsNotANameIsRefused) {
  auto feature = [](const std::string& kind) {
    return R"({"type":"FeatureCollection","features":[{"type":"Feature","properties":{"kind":)" + kind +
           R"(},"geometry":{"type":"Polygon","coordinates":[[[13.405,55.703],[13.408,55.703],[13.408,55.705],[13.405,55.703]]]}}]})";
  };
  EXPECT_NE(refusal(feature("5"), "r.geojson").find("r.geojson: feature 0: properties.kind: number where a name is due"),
            std::string::npos)
      << refusal(feature("5"), "r.geojson");
  EXPECT_NE(refusal(feature("[\"water\"]"), "r.geojson").find("properties.kind: array where"), std::string::npos);
  EXPECT_EQ(kind_of(parse_polygon_features(feature("null"), "r.geojson", kFrame).at(0)), "");
  EXPECT_EQ(kind_of(parse_polygon_features(feature("\"water\""), "r.geojson", kFrame).at(0)), "water");
  // A known kind drawn another way is that kind, not an area of the operator's own.
  for (const auto& [drawn, kind] : std::vector<std::pair<std::string, std::string>>{
           {"Water", "water"}, {" no-fly ", "no_fly"}, {"No Fly", "no_fly"}, {"WATER", "water"},
           {"Area-Limit", "area_limit"}, {"sector B", "sector B"}, {"no-fly-ish", "no-fly-ish"}})
    EXPECT_EQ(kind_of(parse_polygon_features(feature("\"" + drawn + "\""), "r.geojson", kFrame).at(0)), kind) << drawn;
}

// A KML saved as UTF-16 (with or without its byte order mark) reads as the UTF-8 one; a GeoJSON
// saved so is named as UTF-16 rather than "invalid literal".
TEST(PolygonFile, Utf16KmlIsReadAndUtf16GeoJsonNamed) {
  const Polygon a = make_polygon({{0, 0}, {0, 50}, {50, 50}, {50, 0}, {0, 0}});
  const std::string kml = kml_of({{"sector A", "water", {a}}}, kFrame, "k");
  auto utf16le = [](const std::string& ascii) {
    std::string out;
    for (const char c : ascii) out += std::string{c, '\0'};
    return out;
  };
  auto utf16be = [](const std::string& ascii) {
    std::string out;
    for (const char c : ascii) out += std::string{'\0', c};
    return out;
  };
  auto utf32le = [](const std::string& ascii) {
    std::string out;
    for (const char c : ascii) out += std::string{c, '\0', '\0', '\0'};
    return out;
  };
  for (const std::string& text : {"\xFF\xFE" + utf16le(kml), utf16le(kml), "\xFF\xFE" + utf16le(" \r\n" + kml),
                                  utf16le("\n" + kml), "\xFE\xFF" + utf16be("\n" + kml), utf16be(kml),
                                  std::string("\xFF\xFE\0\0", 4) + utf32le("\n" + kml), utf32le(kml)}) {
    const auto features = parse_polygon_features(text, "k.kml", kFrame);
    ASSERT_EQ(features.size(), 1u);
    EXPECT_EQ(kind_of(features[0]), "water");
    EXPECT_NEAR(area_m2(shapes_of(features)), 2500.0, 1.0);
  }
  EXPECT_NE(refusal("\xFF\xFE" + utf16le(R"({"type":"FeatureCollection","features":[]})"), "r.geojson").find("r.geojson: UTF-16"),
            std::string::npos);
}

// An empty kind column (QGIS exports it as an empty ExtendedData value) leaves the kind to the name.
TEST(PolygonFile, ABlankKmlKindFallsBackToTheName) {
  const std::string ring = "13.405,55.703 13.408,55.703 13.408,55.705 13.405,55.703";
  auto placemark = [&](const std::string& name, const std::string& kind_value) {
    return "<kml><Placemark><name>" + name + "</name><ExtendedData><Data name=\"kind\"><value>" + kind_value +
           "</value></Data></ExtendedData><Polygon><outerBoundaryIs><LinearRing><coordinates>" + ring +
           "</coordinates></LinearRing></outerBoundaryIs></Polygon></Placemark></kml>";
  };
  EXPECT_EQ(kind_of(parse_polygon_features(placemark("Pond (water)", ""), "k.kml", kFrame).at(0)), "water");
  EXPECT_EQ(kind_of(parse_polygon_features(placemark("Pond (water)", " "), "k.kml", kFrame).at(0)), "water");
  EXPECT_EQ(kind_of(parse_polygon_features(placemark("Pond (water)", "road"), "k.kml", kFrame).at(0)), "road");
  EXPECT_EQ(kind_of(parse_polygon_features(placemark("Sector B", ""), "k.kml", kFrame).at(0)), "");
}

// A name names a kind by whole words: a search sector called "Waterloo meadow" is not water, and
// losing it to the excluded regions would leave it unsearched without a word.
TEST(PolygonFile, AKmlNameNamesAKindOnlyByAWholeWord) {
  const std::string ring = "13.405,55.703 13.408,55.703 13.408,55.705 13.405,55.703";
  auto kind_named = [&](const std::string& name) {
    const std::string kml = "<kml><Placemark><name>" + name +
                            "</name><Polygon><outerBoundaryIs><LinearRing><coordinates>" + ring +
                            "</coordinates></LinearRing></outerBoundaryIs></Polygon></Placemark></kml>";
    return kind_of(parse_polygon_features(kml, "k.kml", kFrame).at(0));
  };
  for (const char* area : {"Waterloo meadow", "Broadway park", "Crossroads", "Railroad sector", "roadside",
                           "No flyfishing zone", "Field by the schoolbuilding", "Sector B"})
    EXPECT_EQ(kind_named(area), "") << area;
  EXPECT_EQ(kind_named("Open water"), "water");
  EXPECT_EQ(kind_named("Farm buildings"), "building");
  EXPECT_EQ(kind_named("Sector B along the ROAD"), "road");
  EXPECT_EQ(kind_named("roads (north)"), "road");
  EXPECT_EQ(kind_named("No-fly: mast"), "no_fly");
  EXPECT_EQ(kind_named("no_fly zone"), "no_fly");
  EXPECT_EQ(kind_named("NOFLY"), "no_fly");
}

TEST(PolygonFile, ADirectoryOrAFifoIsNotReadAsAnEmptyFile) {
  const auto dir = sar::test::scratch_dir("polygon-file-special");
  EXPECT_THROW((void)read_polygon_features(dir, kFrame), InputError);
  try {
    (void)read_text_file(dir);
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("is a directory"), std::string::npos) << e.what();
  }
  const auto fifo = dir / "area.fifo";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  try {
    (void)read_text_file(fifo);  // would block for ever on open
    ADD_FAILURE() << "read a FIFO";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("not a regular file"), std::string::npos) << e.what();
  }
}

TEST(PolygonFile, GeoJsonWrittenFollowsRfc7946) {
  const Polygon area = make_polygon({{0, 0}, {0, 400}, {300, 400}, {300, 0}, {0, 0}}, {{{100, 100}, {200, 100}, {200, 150}, {100, 100}}});
  const nlohmann::json g = polygon_geometry({area}, kFrame);
  ASSERT_EQ(g["type"], "Polygon");
  auto signed_area = [](const nlohmann::json& ring) {  // shoelace in lon/lat: > 0 counterclockwise
    double a = 0;
    for (std::size_t i = 0; i + 1 < ring.size(); ++i)
      a += ring[i][0].get<double>() * ring[i + 1][1].get<double>() - ring[i + 1][0].get<double>() * ring[i][1].get<double>();
    return a / 2;
  };
  EXPECT_GT(signed_area(g["coordinates"][0]), 0);  // exterior counterclockwise
  EXPECT_LT(signed_area(g["coordinates"][1]), 0);  // hole clockwise
  const double lon = g["coordinates"][0][1][0].get<double>();
  EXPECT_EQ(lon, std::round(lon * 1e7) / 1e7);      // 7 decimals, 1 cm
}

TEST(PolygonFile, BadFilesAreRefusedNamingTheElementOrKey) {
  const std::string ring = "13.405,55.703 13.408,55.703 13.408,55.705 13.405,55.703";
  auto placemark = [&](const std::string& coordinates) {
    return "<kml><Placemark><name>A</name><Polygon><outerBoundaryIs><LinearRing><coordinates>" + coordinates +
           "</coordinates></LinearRing></outerBoundaryIs></Polygon></Placemark></kml>";
  };
  const std::vector<std::pair<std::string, std::string>> cases{
      {"<kml><Placemark><name>A</name>\n<Polygon></Placemark></kml>", "line 2: not well-formed XML"},
      {"<gpx><wpt/></gpx>", "root is <gpx>, not <kml>"},
      {"<kml><Document><Placemark><Point><coordinates>1,2</coordinates></Point></Placemark></Document></kml>",
       "without any Placemark holding a Polygon"},
      {placemark("13.405;55.703 13.408,55.703 13.408,55.705"), "Placemark 0 'A' Polygon 0 outerBoundaryIs <coordinates> tuple 0"},
      {placemark("13.405,95.703 13.408,55.703 13.408,55.705"), "is not a longitude and latitude"},
      {placemark("13.405,55.703,0,7 13.408,55.703 13.408,55.705"), "more than lon,lat,alt"},
      {"<kml><Placemark><Polygon><outerBoundaryIs/></Polygon></Placemark></kml>", "without <outerBoundaryIs><LinearRing>"},
      {placemark("13.405,55.703 13.408,55.705 13.408,55.703 13.405,55.705"), "self-intersection"},
      {R"({"fileType": "Plan", "mission": {"items": [{"type": "ComplexItem", "complexItemType": "survey", "polygon": [[55.7, 13.4], [55.7, "east"]]}]}})",
       "mission.items[0].polygon[1]: expected [lat, lon]"},
      {R"({"fileType": "Plan", "geoFence": {"circles": [{"inclusion": false, "circle": {"center": [55.703, 13.405], "radius": -5}}]}})",
       "geoFence.circles[0].circle.radius"},
      {R"({"fileType": "Plan", "mission": {"items": []}})", "no survey polygon and no geofence"},
      {R"({"fileType": "Plan", "geoFence": {"polygons": [{"inclusion": "yes", "polygon": []}]}})", "geoFence.polygons[0].inclusion"},
      {placemark(""), "a ring needs at least 3 positions, got 0"},
      {placemark("13.405,55.703 13.408,55.703"), "a ring needs at least 3 positions, got 2"},
      {R"({"fileType": "Plan", "geoFence": {"polygons": [{"inclusion": false, "polygon": [[55.7, 13.4], [55.71, 13.4]]}]}})",
       "plan.geoFence.polygons[0].polygon: a polygon needs at least 3 positions, got 2"},
      {"<kml><Placemark><Polygon><outerBoundaryIs><LinearRing><coordinates>" + ring +
           "</coordinates></LinearRing></outerBoundaryIs><outerBoundaryIs/></Polygon></Placemark></kml>",
       "2 <outerBoundaryIs>; a Polygon has one"}};
  for (const auto& [text, reason] : cases) {
    const std::string message = refusal(text, "drawn.file");
    EXPECT_NE(message.find("drawn.file"), std::string::npos) << message;
    EXPECT_NE(message.find(reason), std::string::npos) << "expected '" << reason << "' in: " << message;
  }
  EXPECT_NO_THROW((void)parse_polygon_features(placemark(ring), "drawn.kml", kFrame));
}

// Ground truth (a recording's truth.geojson, a mission's output): each bad body names the file and
// the feature; before, a body without properties was a raw JSON exception and one at latitude 95
// was replayed as a body of the map.
TEST(PolygonFile, TruthPointsAreReadOrRefusedNamingTheFeature) {
  const std::filesystem::path file = std::filesystem::path(::testing::TempDir()) / "truth-points.geojson";
  auto read = [&](const std::string& features) {
    std::ofstream(file) << R"({"type": "FeatureCollection", "features": [)" + features + "]}";
    return read_point_features(file);
  };
  auto point = [](const std::string& coordinates, const std::string& properties) {
    return R"({"type": "Feature", "geometry": {"type": "Point", "coordinates": )" + coordinates + "}" +
           (properties.empty() ? "" : R"(, "properties": )" + properties) + "}";
  };
  const auto bodies = read(point("[13.4, 55.7]", R"({"id": "b1", "kind": "dummy"})") + "," +
                           point("[13.5, 55.8, 3]", R"({"id": "b2"})"));
  ASSERT_EQ(bodies.size(), 2u);
  EXPECT_EQ(bodies[0].id, "b1");
  EXPECT_EQ(bodies[0].kind, "dummy");
  EXPECT_DOUBLE_EQ(bodies[0].lat_deg, 55.7);
  EXPECT_DOUBLE_EQ(bodies[1].lon_deg, 13.5);
  EXPECT_EQ(bodies[1].kind, "person");
  const std::vector<std::pair<std::string, std::string>> cases{
      {point("[13.4, 55.7]", ""), "feature 0: properties.id: missing"},
      {point("[13.4, 55.7]", R"({"id": ""})"), "feature 0: properties.id: empty"},
      {point("[13.4, 55.7]", R"({"id": "c", "kind": "car"})"),
       "feature 0: properties.kind: 'car' is not person or dummy"},
      {point("[200, 95]", R"({"id": "b"})"),
       "feature 0: latitude 95, longitude 200 is outside [-90, 90] x [-180, 180]"},
      {point("[13.4]", R"({"id": "b"})"), "feature 0: coordinates are not a [lon, lat] position"},
      {point(R"(["13.4", 55.7])", ""), "feature 0: coordinates are not a [lon, lat] position"},
      {R"({"type": "Feature", "geometry": {"type": "Polygon", "coordinates": []}})",
       "feature 0: its geometry is not a Point"},
      {point("[13.4, 55.7]", R"({"id": "b"})") + "," + R"({"type": "Feature"})",
       "feature 1: its geometry is not a Point"},
      {point("[13.4, 55.7]", R"({"id": 7})"), "feature 0: properties.id: expected a string"},
      {point("[13.4, 55.7]", R"({"id": "b"})") + "," + point("[13.4, 55.7]", R"({"id": "b"})"),
       "feature 1: id 'b' given twice"},
      {"[]", "feature 0: not a GeoJSON Feature"}};
  for (const auto& [features, reason] : cases) {
    try {
      (void)read(features);
      ADD_FAILURE() << "accepted: " << features;
    } catch (const InputError& e) {
      const std::string message = e.what();
      EXPECT_NE(message.find(file.string()), std::string::npos) << message;
      EXPECT_NE(message.find(reason), std::string::npos) << "expected '" << reason << "' in: " << message;
    }
  }
  std::ofstream(file) << R"({"type": "Feature", "features": []})";
  EXPECT_THROW((void)read_point_features(file), InputError);
}

// Hostile XML: an entity bomb is not expanded, and nesting deeper than any stack is walked
// without recursion (a hang or a crash here fails the suite's time limit or the run).
TEST(PolygonFile, XmlBombsAndDeepNestingAreAnsweredQuickly) {
  std::string bomb = "<?xml version=\"1.0\"?><!DOCTYPE kml [<!ENTITY a \"aaaaaaaaaa\">";
  for (char c = 'b'; c <= 'j'; ++c)
    bomb += std::string("<!ENTITY ") + c + " \"" + std::string(10, '&') + "\">";  // placeholders, replaced below
  for (char c = 'b'; c <= 'j'; ++c) {
    std::string refs;
    for (int k = 0; k < 10; ++k) refs += std::string("&") + static_cast<char>(c - 1) + ";";
    bomb.replace(bomb.find(std::string(10, '&')), 10, refs);
  }
  bomb += "]><kml><Placemark><name>&j;</name></Placemark></kml>";
  EXPECT_FALSE(refusal(bomb).empty());
  std::string deep = "<kml>";
  for (int i = 0; i < 200'000; ++i) deep += "<Folder>";
  for (int i = 0; i < 200'000; ++i) deep += "</Folder>";
  deep += "</kml>";
  EXPECT_NE(refusal(deep).find("without any Placemark"), std::string::npos);
}

// Every reader holds a ring to the same 200 000 vertices: GeoJSON as KML and .plan do.
TEST(PolygonFile, AGeoJsonRingOfMoreThan200000VerticesIsRefused) {
  auto circle = [](int n) {
    nlohmann::json ring = nlohmann::json::array();
    for (int i = 0; i <= n; ++i) {
      const double a = 2 * M_PI * (i % n) / n;
      ring.push_back({13.405 + 0.002 * std::cos(a), 55.703 + 0.001 * std::sin(a)});
    }
    return nlohmann::json{{"type", "Polygon"}, {"coordinates", {ring}}}.dump();
  };
  EXPECT_EQ(parse_polygon_features(circle(200'000), "big.geojson", kFrame).size(), 1u);
  EXPECT_NE(refusal(circle(200'001), "bigger.geojson").find("bigger.geojson"), std::string::npos);
  EXPECT_NE(refusal(circle(200'001), "bigger.geojson").find("more than 200000 vertices in one ring"),
            std::string::npos);
}

}  // namespace
}  // namespace sar::geo
