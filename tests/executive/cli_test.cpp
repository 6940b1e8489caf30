// The `sar` binary as users run it: exit codes, messages naming what is wrong, files written.
#include <sar/db/database.hpp>
#include <sar/detection/region_model.hpp>
#include <sar/tools/plan_scenarios.hpp>

#include "run_sar.hpp"
#include "test_data.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <sstream>

namespace {

using sar::test::sar_run;
using sar::test::sar_run_binary;
using sar::test::CommandResult;

const std::string kCamera = std::string(SAR_SOURCE_DIR) + "/data/cameras/dji-fc6310r-1368.yaml";

TEST(GeoLocate, PrintsTheGroundPointAsJson) {
  const CommandResult r = sar_run("geo locate --camera " + kCamera +
                        " --lat 55.7 --lon 13.4 --alt 110 --roll 0 --pitch 0 --yaw 0 --tilt -90 --pixel 681.385,462.0 "
                        "--ground-alt 60");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto j = nlohmann::json::parse(r.output);
  EXPECT_NEAR(j["lat_deg"].get<double>(), 55.7, 1e-6);  // the principal point straight down
  EXPECT_NEAR(j["range_m"].get<double>(), 50.0, 1e-3);
}

TEST(GeoLocate, BadInputExitsWith2AndSaysWhy) {
  const CommandResult sky = sar_run("geo locate --camera " + kCamera +
                          " --lat 55.7 --lon 13.4 --alt 110 --roll 0 --pitch 0 --yaw 0 --tilt 10 --pixel 684,456");
  EXPECT_EQ(sky.exit_code, 2);
  EXPECT_NE(sky.output.find("away from the ground"), std::string::npos) << sky.output;
  const CommandResult pitch = sar_run("geo locate --camera " + kCamera +
                            " --lat 55.7 --lon 13.4 --alt 110 --roll 0 --pitch 95 --yaw 0 --pixel 684,456");
  EXPECT_EQ(pitch.exit_code, 2);
  EXPECT_NE(pitch.output.find("pitch"), std::string::npos) << pitch.output;
  const CommandResult missing = sar_run("geo locate --camera /nonexistent.yaml --lat 1 --lon 1 --alt 1 --roll 0 --pitch 0 "
                              "--yaw 0 --pixel 1,1");
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_NE(missing.output.find("/nonexistent.yaml"), std::string::npos) << missing.output;
  // Options that another one makes moot would be ignored without a word: refused, both named.
  for (const std::string& both :
       {std::string("--image x.jpg --lat 10"), std::string("--tilt -90 --gimbal-pitch -90"),
        std::string("--dem x.tif --ground-alt 5")}) {
    const CommandResult moot = sar_run("geo locate --camera " + kCamera + " " + both);
    EXPECT_EQ(moot.exit_code, 2) << both << ": " << moot.output;
    EXPECT_NE(moot.output.find("excludes"), std::string::npos) << both << ": " << moot.output;
  }
  // An absurd angle is said in six digits, not in the three hundred of std::to_string.
  const CommandResult huge =
      sar_run("geo locate --camera " + kCamera +
              " --lat 55.7 --lon 13.4 --alt 110 --roll 1e300 --pitch 0 --yaw 0 --tilt -90");
  EXPECT_EQ(huge.exit_code, 2) << huge.output;
  EXPECT_NE(huge.output.find("roll: 1e+300 deg"), std::string::npos) << huge.output;
  EXPECT_LT(huge.output.size(), 300u) << huge.output;
}

// A still instead of typed angles: the H20N's XMP pose and EXIF camera; its centre lands on the
// laser rangefinder's target (the geometry is checked in tests/flight/dji_test.cpp).
TEST(GeoLocate, FromADjiStillsXmpOntoItsLaserTarget) {
  SAR_REQUIRE_SHARED_DATA("dji-m300-h20n");
  const std::string still = (sar::test::shared_data_dir() / "dji-m300-h20n/DJI_0006_R.JPG").string();
  const CommandResult flat = sar_run("geo locate --image " + still);
  ASSERT_EQ(flat.exit_code, 0) << flat.output;
  const auto j = nlohmann::json::parse(flat.output);
  EXPECT_LT(j["from_laser_target_m"].get<double>(), 2.0);
  EXPECT_NE(j["intrinsics"].get<std::string>().find("EXIF"), std::string::npos);
  const CommandResult at_target = sar_run("geo locate --image " + still + " --ground-alt 47.0");
  ASSERT_EQ(at_target.exit_code, 0) << at_target.output;
  EXPECT_LT(nlohmann::json::parse(at_target.output)["from_laser_target_m"].get<double>(), 0.5);
  const CommandResult not_a_still = sar_run("geo locate --image " + kCamera);
  EXPECT_EQ(not_a_still.exit_code, 2) << not_a_still.output;
  EXPECT_NE(not_a_still.output.find(kCamera), std::string::npos) << not_a_still.output;
}

// The binary that would fly carries the executive and its plugin host only: nothing of the
// simulator, the evaluation or the benchmarks (the simulator reaches it only as a plugin).
TEST(OnboardBinary, HoldsNeitherTheSimulatorNorTheTools) {
  const std::string onboard = (std::filesystem::path(SAR_BINARY).parent_path() / "sar-onboard").string();
  FILE* p = popen(("nm -C " + onboard + " 2>&1").c_str(), "r");
  ASSERT_NE(p, nullptr);
  long symbols = 0, foreign = 0;
  char line[8192];
  while (fgets(line, sizeof line, p)) {
    ++symbols;
    const std::string l(line);
    for (const char* ns : {"sar::sim::", "sar::tools::", "sar::detection::"})
      if (l.find(ns) != std::string::npos) ++foreign;
  }
  ASSERT_EQ(pclose(p), 0);
  EXPECT_GT(symbols, 1000);
  EXPECT_EQ(foreign, 0);
  const CommandResult eval = sar_run_binary(onboard, "eval mission /tmp");
  EXPECT_EQ(eval.exit_code, 2) << eval.output;  // not a command of this binary
}

namespace {
int count_of(const std::string& text, const std::string& what) {
  int n = 0;
  for (std::size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}
}  // namespace

TEST(DbExport, ConfirmedBodiesToGeojsonKmlCsv) {
  const auto dir = sar::test::scratch_dir("cli-export");
  {
    sar::db::Database db = sar::db::Database::open(dir / "map.sqlite", {55.7, 13.4, 60.0});
    sar::db::Location body;
    body.north_m = 5;
    body.n_obs = 3;
    body.t_frame_s = 6;
    body.t_body_s = 5;
    body.status = sar::db::LocationStatus::confirmed;
    db.insert_location(body);
    sar::db::Location maybe = body;
    maybe.north_m = 50;
    maybe.t_body_s = 1;
    maybe.status = sar::db::LocationStatus::rejected;
    db.insert_location(maybe);
  }
  const std::string map = (dir / "map.sqlite").string();
  CommandResult r = sar_run("db export " + map + " --geojson " + (dir / "b.geojson").string() + " --kml " +
                  (dir / "b.kml").string() + " --csv " + (dir / "b.csv").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("1 confirmed bodies"), std::string::npos) << r.output;
  const auto gj = nlohmann::json::parse(sar::test::read_text(dir / "b.geojson"));
  EXPECT_EQ(gj["features"].size(), 2u);  // the point and its ellipse
  EXPECT_NE(sar::test::read_text(dir / "b.kml").find("<Placemark>"), std::string::npos);
  // For a handheld GPS and a TAK device: one waypoint and one event per confirmed body.
  r = sar_run("db export " + map + " --gpx " + (dir / "b.gpx").string() + " --cot " + (dir / "b.cot").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string gpx = sar::test::read_text(dir / "b.gpx"), cot = sar::test::read_text(dir / "b.cot");
  EXPECT_EQ(count_of(gpx, "<wpt "), 1) << gpx;
  EXPECT_EQ(count_of(cot, "<event "), 1) << cot;
  // Named by the map's uid too: another mission's map.sqlite (every mission's merged map has
  // one name) holds its own body 1, and TAK would move one marker onto the other.
  const std::string uid = sar::db::Database::open_existing(dir / "map.sqlite").map_uid().substr(0, 8);
  EXPECT_NE(cot.find("uid=\"sar-map-" + uid + "-body-1\""), std::string::npos) << cot;
  {
    const auto other = dir / "other";
    std::filesystem::create_directories(other);
    sar::db::Database db = sar::db::Database::open(other / "map.sqlite", {55.7, 13.4, 60.0});
    db.insert_location(sar::db::Database::open_existing(dir / "map.sqlite").locations().front());
  }
  r = sar_run("db export " + (dir / "other" / "map.sqlite").string() + " --cot " +
              (dir / "other.cot").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string other_cot = sar::test::read_text(dir / "other.cot");
  EXPECT_EQ(count_of(other_cot, "-body-1\""), 1) << other_cot;
  EXPECT_EQ(other_cot.find("uid=\"sar-map-" + uid + "-body-1\""), std::string::npos) << other_cot;
  r = sar_run("db export " + map + " --gpx " + (dir / "same").string() + " --cot " + (dir / "." / "same").string());
  EXPECT_EQ(r.exit_code, 2);  // one file spelled two ways is still one file
  EXPECT_NE(r.output.find("already the file of --gpx"), std::string::npos) << r.output;
  r = sar_run("db export " + map + " --gpx /dev/full");
  EXPECT_EQ(r.exit_code, 2);  // a full disk is a failure, not "exported"
  EXPECT_NE(r.output.find("/dev/full: write failed"), std::string::npos) << r.output;
  r = sar_run("db export " + map + " --gpx " + map);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("--gpx " + map + ": that is the map being exported"), std::string::npos) << r.output;
  r = sar_run("db export " + map + " --all --csv " + (dir / "all.csv").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string csv = sar::test::read_text(dir / "all.csv");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 3);
  r = sar_run("db export " + (dir / "absent.sqlite").string() + " --csv x.csv");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("absent.sqlite"), std::string::npos) << r.output;
}

TEST(DbImportRegions, BadFileImportsNothingAndNamesTheFeature) {
  const auto dir = sar::test::scratch_dir("cli-import");
  { std::ofstream(dir / "bad.geojson") << R"({"type":"FeatureCollection","features":[{"type":"Feature","properties":{"kind":"water"},"geometry":{"type":"Polygon","coordinates":[[[13.4,55.7],[13.401,55.7],[13.401,55.701]]]}}]})"; }
  const CommandResult r = sar_run("db import-regions " + (dir / "map.sqlite").string() + " " + (dir / "bad.geojson").string() +
                        " --origin 55.7,13.4,60");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("feature 0"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("not closed"), std::string::npos) << r.output;
}

// An existing map keeps its origin: a different --origin is refused rather than ignored, the same
// one (or none) imports into the map's frame.
TEST(DbImportRegions, AnExistingMapsOriginIsNotSilentlyReplaced) {
  const auto dir = sar::test::scratch_dir("cli-import-origin");
  { std::ofstream(dir / "r.geojson") << R"({"type":"FeatureCollection","features":[{"type":"Feature","properties":{"kind":"water"},"geometry":{"type":"Polygon","coordinates":[[[13.4,55.7],[13.401,55.7],[13.401,55.701],[13.4,55.7]]]}}]})"; }
  const std::string import = "db import-regions " + (dir / "map.sqlite").string() + " " + (dir / "r.geojson").string();
  CommandResult r = sar_run(import + " --origin 55.7,13.4,60");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = sar_run(import + " --origin 55.71,13.4,60");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("--origin: " + (dir / "map.sqlite").string() + " exists with its own origin"), std::string::npos)
      << r.output;
  EXPECT_EQ(sar_run(import + " --origin 55.7,13.4").exit_code, 2);
  EXPECT_EQ(sar_run(import + " --origin 55.7,13.4,60").exit_code, 0);
  EXPECT_EQ(sar_run(import).exit_code, 0);
  r = sar_run(import);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("0 excluded regions imported into " + (dir / "map.sqlite").string() + " (1 already held, or given twice)"),
            std::string::npos)
      << r.output;
  EXPECT_EQ(sar::db::Database::open_existing(dir / "map.sqlite").count_rows("excluded_regions"), 1);

  // An empty file is no map yet: it needs an origin, and keeps none it was not given.
  { std::ofstream(dir / "empty.sqlite"); }
  const std::string into_empty = "db import-regions " + (dir / "empty.sqlite").string() + " " + (dir / "r.geojson").string();
  r = sar_run(into_empty);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("--origin LAT,LON,ALT (three numbers) is needed to create"), std::string::npos) << r.output;
  EXPECT_EQ(std::filesystem::file_size(dir / "empty.sqlite"), 0u);
  r = sar_run(into_empty + " --origin 55.7,13.4");
  EXPECT_NE(r.output.find("is needed to create " + (dir / "empty.sqlite").string() + ", got 2"), std::string::npos) << r.output;
  r = sar_run(into_empty + " --origin 55.7,13.4,60");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NEAR(sar::db::Database::open_existing(dir / "empty.sqlite").frame().origin().lat_deg, 55.7, 1e-9);
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// sar plan

namespace {

struct PlanInputs {
  std::filesystem::path dir, area, nofly, vehicles, bodies;
};

PlanInputs write_plan_inputs(const std::string& name) {
  PlanInputs in;
  in.dir = sar::test::scratch_dir(name);
  const auto scan = sar::tools::complex_scan_problem();
  in.area = in.dir / "area.geojson";
  in.nofly = in.dir / "nofly.geojson";
  in.vehicles = in.dir / "vehicles.json";
  std::ofstream(in.area) << sar::tools::polygons_geojson(scan.area, scan.frame).dump();
  std::ofstream(in.nofly) << sar::tools::polygons_geojson(scan.no_fly, scan.frame, "no_fly").dump();
  std::ofstream(in.vehicles) << sar::tools::vehicles_json(scan.vehicles).dump();
  const auto delivery = sar::tools::delivery_problem();
  nlohmann::json features = nlohmann::json::array();
  for (const auto& b : delivery.bodies) {
    const auto g = scan.frame.to_geodetic({b.position.y(), b.position.x(), 0.0});
    features.push_back({{"type", "Feature"},
                        {"properties", {{"id", b.id}, {"p_body", b.p_body}, {"status", "confirmed"}}},
                        {"geometry", {{"type", "Point"}, {"coordinates", {g.lon_deg, g.lat_deg}}}}});
  }
  in.bodies = in.dir / "bodies.geojson";
  std::ofstream(in.bodies) << nlohmann::json{{"type", "FeatureCollection"}, {"features", features}}.dump();
  std::ofstream(in.dir / "delivery-nofly.geojson") << sar::tools::polygons_geojson(delivery.no_fly, scan.frame, "no_fly").dump();
  return in;
}

const std::string kPalCamera = std::string(SAR_SOURCE_DIR) + "/data/cameras/pal-50deg.yaml";

}  // namespace

TEST(PlanScan, WritesPlansAndPrintsMetrics) {
  const PlanInputs in = write_plan_inputs("cli_plan_scan");
  // The area's scan with the frame inset and the lean margin takes three RMAX about an hour each,
  // one of them a few seconds over the scenario's 3600 s: this test is of the files, not the range.
  nlohmann::json vehicles = nlohmann::json::parse(std::ifstream(in.vehicles));
  for (auto& v : vehicles["vehicles"]) v["endurance_s"] = 5400.0;
  std::ofstream(in.vehicles) << vehicles.dump();
  const auto out = in.dir / "out";
  const CommandResult r = sar_run("plan scan --area " + in.area.string() + " --nofly " + in.nofly.string() +
                                  " --vehicles " + in.vehicles.string() + " --camera " + kPalCamera + " --out " +
                                  out.string() + " --json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto j = nlohmann::json::parse(r.output);
  EXPECT_EQ(j["coverage"].get<double>(), 1.0);
  EXPECT_GE(j["min_observation_s"].get<double>(), 5.0);
  EXPECT_EQ(j["vehicles"].size(), 3u);
  for (const char* id : {"uav1", "uav2", "uav3"}) {
    const auto plan = nlohmann::json::parse(sar::test::read_text(out / (std::string("scan-") + id + ".plan")));
    EXPECT_EQ(plan["fileType"], "Plan");
  }
  EXPECT_TRUE(std::filesystem::exists(out / "scan-routes.kml"));
}

TEST(PlanScan, BadVehicleFileNamesTheKeyAndExitsWithTwo) {
  const PlanInputs in = write_plan_inputs("cli_plan_scan_bad");
  std::ofstream(in.vehicles) << R"({"vehicles":[{"id":"uav1","home":{"lat":55.69,"lon":13.44,"alt_m":60},"altitude_m":-5}]})";
  const CommandResult r = sar_run("plan scan --area " + in.area.string() + " --vehicles " + in.vehicles.string() +
                                  " --camera " + kPalCamera + " --out " + (in.dir / "out").string());
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("vehicles[0].altitude_m"), std::string::npos) << r.output;
}

TEST(PlanDelivery, FromBodiesGeoJson) {
  const PlanInputs in = write_plan_inputs("cli_plan_delivery");
  const auto delivery = sar::tools::delivery_problem();
  const auto frame = sar::tools::complex_scan_problem().frame;
  const auto base = frame.to_geodetic({delivery.base.y(), delivery.base.x(), 0.0});
  std::ofstream(in.vehicles) << sar::tools::vehicles_json(delivery.vehicles).dump();
  const auto out = in.dir / "out";
  char base_arg[64];
  std::snprintf(base_arg, sizeof base_arg, "%.9f,%.9f", base.lat_deg, base.lon_deg);
  const CommandResult r = sar_run("plan delivery --map " + in.bodies.string() + " --base " + base_arg + " --nofly " +
                                  (in.dir / "delivery-nofly.geojson").string() + " --vehicles " + in.vehicles.string() +
                                  " --out " + out.string() + " --json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto j = nlohmann::json::parse(r.output);
  EXPECT_EQ(j["served"], 11);
  EXPECT_TRUE(j["unreachable"].empty());
  EXPECT_TRUE(std::filesystem::exists(out / "delivery-uav1.plan"));
  EXPECT_TRUE(std::filesystem::exists(out / "delivery-routes.geojson"));
  // A MultiPoint is its points, each a body; our error ellipses are skipped; any other shape is
  // refused, naming its feature, since a body dropped without a word is one nobody flies to.
  {
    nlohmann::json multi = nlohmann::json::parse(std::ifstream(in.bodies));
    auto& f = multi["features"];
    ASSERT_GE(f.size(), 2u);
    ASSERT_EQ(f[0]["geometry"]["type"], "Point");
    ASSERT_EQ(f[1]["geometry"]["type"], "Point");
    nlohmann::json pair = {
        {"type", "Feature"},
        {"properties", {{"id", "pair"}}},
        {"geometry",
         {{"type", "MultiPoint"},
          {"coordinates", {f[0]["geometry"]["coordinates"], f[1]["geometry"]["coordinates"]}}}}};
    nlohmann::json ellipse = {{"type", "Feature"},
                              {"properties", {{"id", 1}, {"role", "error_ellipse_95"}}},
                              {"geometry",
                               {{"type", "Polygon"},
                                {"coordinates",
                                 {{f[0]["geometry"]["coordinates"], f[1]["geometry"]["coordinates"],
                                   f[2]["geometry"]["coordinates"], f[0]["geometry"]["coordinates"]}}}}}};
    f.erase(f.begin(), f.begin() + 2);
    f.push_back(pair);
    f.push_back(ellipse);
    std::ofstream(in.dir / "multi.geojson") << multi.dump();
    const CommandResult r2 =
        sar_run("plan delivery --map " + (in.dir / "multi.geojson").string() + " --base " + base_arg +
                " --nofly " + (in.dir / "delivery-nofly.geojson").string() + " --vehicles " +
                in.vehicles.string() + " --out " + (in.dir / "out-multi").string() + " --json");
    ASSERT_EQ(r2.exit_code, 0) << r2.output;
    EXPECT_EQ(nlohmann::json::parse(r2.output)["served"], 11) << r2.output;
    EXPECT_NE(r2.output.find("pair.2"), std::string::npos) << r2.output;
    ellipse["properties"].erase("role");
    f.push_back(ellipse);
    std::ofstream(in.dir / "area.geojson") << multi.dump();
    const CommandResult area =
        sar_run("plan delivery --map " + (in.dir / "area.geojson").string() + " --base " + base_arg +
                " --vehicles " + in.vehicles.string() + " --out " + (in.dir / "out-area").string());
    EXPECT_EQ(area.exit_code, 2) << area.output;
    EXPECT_NE(area.output.find("feature " + std::to_string(f.size() - 1) +
                               ": geometry type 'Polygon' is not a body"),
              std::string::npos)
        << area.output;
  }
  // Two bodies of one id: trips "to dup" and "to dup" send the ground team nowhere in particular.
  nlohmann::json bodies = nlohmann::json::parse(std::ifstream(in.bodies));
  ASSERT_GE(bodies["features"].size(), 2u);
  for (auto& f : bodies["features"]) f["properties"]["id"] = "dup";
  std::ofstream(in.dir / "dup.geojson") << bodies.dump();
  const CommandResult dup =
      sar_run("plan delivery --map " + (in.dir / "dup.geojson").string() + " --base " + base_arg +
              " --vehicles " + in.vehicles.string() + " --out " + (in.dir / "out-dup").string());
  EXPECT_EQ(dup.exit_code, 2) << dup.output;
  EXPECT_NE(dup.output.find("feature 1: properties.id 'dup' is feature 0's too"), std::string::npos)
      << dup.output;
  // A base inside one of the --nofly file's zones: the file, the feature and its name are said.
  const double d = 20.0 / 111'320.0;
  nlohmann::json zones = nlohmann::json::parse(std::ifstream(in.dir / "delivery-nofly.geojson"));
  ASSERT_TRUE(zones.contains("features"));
  zones["features"].push_back({{"type", "Feature"},
                               {"properties", {{"name", "fuel depot"}}},
                               {"geometry",
                                {{"type", "Polygon"},
                                 {"coordinates",
                                  {{{base.lon_deg - 2 * d, base.lat_deg - d},
                                    {base.lon_deg + 2 * d, base.lat_deg - d},
                                    {base.lon_deg + 2 * d, base.lat_deg + d},
                                    {base.lon_deg - 2 * d, base.lat_deg + d},
                                    {base.lon_deg - 2 * d, base.lat_deg - d}}}}}}});
  std::ofstream(in.dir / "depot.geojson") << zones.dump();
  const CommandResult depot = sar_run("plan delivery --map " + in.bodies.string() + " --base " + base_arg +
                                      " --nofly " + (in.dir / "depot.geojson").string() + " --vehicles " +
                                      in.vehicles.string() + " --out " + (in.dir / "out-depot").string());
  EXPECT_EQ(depot.exit_code, 2) << depot.output;
  const std::string feature = "feature " + std::to_string(zones["features"].size() - 1);
  EXPECT_NE(depot.output.find("--base lies inside no-fly zone " + (in.dir / "depot.geojson").string() + ": " +
                              feature + " ('fuel depot')"),
            std::string::npos)
      << depot.output;
}

namespace {

// The HIT-UAV frames of the 70 m flights (day and night, or those whose names start with one of
// `prefixes`; every camera angle), linked into `dir`.
int link_hit_uav_70m(const std::filesystem::path& dir, const std::vector<std::string>& prefixes = {"0_70_", "1_70_"}) {
  namespace fs = std::filesystem;
  const fs::path hit = sar::test::shared_data_dir() / "hit-uav";
  fs::create_directories(dir / "images");
  fs::create_directories(dir / "annotations");
  int linked = 0;
  for (const auto& e : fs::directory_iterator(hit / "images")) {
    const std::string name = e.path().filename().string();
    if (std::none_of(prefixes.begin(), prefixes.end(), [&](const std::string& p) { return name.rfind(p, 0) == 0; }))
      continue;
    fs::create_symlink(e.path(), dir / "images" / name);
    const std::string xml = e.path().stem().string() + ".xml";
    if (fs::exists(hit / "annotations" / xml)) fs::create_symlink(hit / "annotations" / xml, dir / "annotations" / xml);
    ++linked;
  }
  return linked;
}

// `sar train thermal` on the flights link_hit_uav_70m put in dir, behind the shipped model's filters.
std::string train_thermal_on(const std::filesystem::path& dir) {
  return "train thermal --images " + (dir / "images").string() + " --annotations " + (dir / "annotations").string() +
         " --config " + SAR_SOURCE_DIR + "/data/models/hit-uav-thermal.json";
}

}  // namespace

// `sar eval thermal` measures the shipped detector (filters and region model) unless told otherwise.
TEST(EvalThermal, ByDefaultTheShippedFiltersAndModel) {
  SAR_REQUIRE_SHARED_DATA("hit-uav");
  const std::filesystem::path dir = sar::test::scratch_dir("eval-thermal");
  ASSERT_GT(link_hit_uav_70m(dir), 30);
  const std::string common =
      "eval thermal --json --images " + (dir / "images").string() + " --annotations " + (dir / "annotations").string();
  const std::string models = std::string(SAR_SOURCE_DIR) + "/data/models/";
  const CommandResult shipped = sar_run(common);
  const CommandResult explicit_ = sar_run(common + " --config " + models + "hit-uav-thermal.json --model " + models +
                                          "hit-uav-person.ubj");
  const CommandResult filters = sar_run(common + " --filters-only");
  ASSERT_EQ(shipped.exit_code, 0) << shipped.output;
  ASSERT_EQ(explicit_.exit_code, 0) << explicit_.output;
  ASSERT_EQ(filters.exit_code, 0) << filters.output;
  const auto a = nlohmann::json::parse(shipped.output), b = nlohmann::json::parse(explicit_.output),
             f = nlohmann::json::parse(filters.output);
  EXPECT_NE(a["model"].get<std::string>().find("hit-uav-person.ubj"), std::string::npos);
  EXPECT_EQ(a["recall"], b["recall"]);
  EXPECT_EQ(a["false_per_image"], b["false_per_image"]);
  const auto shipped_model = sar::detection::RegionModel::load(models + "hit-uav-person.ubj");
  EXPECT_DOUBLE_EQ(a["model_threshold"]["day"].get<double>(), shipped_model.threshold(false));
  EXPECT_DOUBLE_EQ(a["model_threshold"]["night"].get<double>(), shipped_model.threshold(true));
  EXPECT_TRUE(f["model"].is_null());
  EXPECT_FALSE(f.contains("model_threshold"));
  EXPECT_EQ(f["config"], "defaults");
  // The model's point: fewer false candidates than the default filters, and no fewer people found.
  EXPECT_LT(a["false_per_image"].get<double>(), 0.6 * f["false_per_image"].get<double>()) << a.dump(1) << f.dump(1);
  EXPECT_GE(a["recall"].get<double>(), f["recall"].get<double>());
  EXPECT_EQ(sar_run(common + " --filters-only --config x.json").exit_code, 2);  // one or the other
}

// Several folders of labelled images count as one set (HIT-UAV's dev images and the rest of its
// train and val splits, say); an image in two of them, or folders without their annotations, are refused.
TEST(EvalThermal, FoldersGivenInPairsCountAsOneSet) {
  SAR_REQUIRE_SHARED_DATA("hit-uav");
  const std::filesystem::path dir = sar::test::scratch_dir("eval-thermal-folders");
  ASSERT_GT(link_hit_uav_70m(dir / "all"), 30);
  ASSERT_GT(link_hit_uav_70m(dir / "day", {"0_70_"}), 10);
  ASSERT_GT(link_hit_uav_70m(dir / "night", {"1_70_"}), 10);
  auto folder = [&](const char* name) {
    return " --images " + (dir / name / "images").string() + " --annotations " + (dir / name / "annotations").string();
  };
  const CommandResult one = sar_run("eval thermal --json" + folder("all"));
  const CommandResult two = sar_run("eval thermal --json" + folder("day") + folder("night"));
  ASSERT_EQ(one.exit_code, 0) << one.output;
  ASSERT_EQ(two.exit_code, 0) << two.output;
  nlohmann::json a = nlohmann::json::parse(one.output), b = nlohmann::json::parse(two.output);
  a.erase("ms_per_image");
  b.erase("ms_per_image");
  EXPECT_EQ(a, b);
  EXPECT_GT(a["persons"].get<int>(), 30);

  const CommandResult twice = sar_run("eval thermal" + folder("all") + folder("day"));
  EXPECT_EQ(twice.exit_code, 2) << twice.output;
  EXPECT_NE(twice.output.find("is also in"), std::string::npos) << twice.output;
  const CommandResult unpaired = sar_run("eval thermal" + folder("day") + " --images " + (dir / "night" / "images").string());
  EXPECT_EQ(unpaired.exit_code, 2) << unpaired.output;
  EXPECT_NE(unpaired.output.find("2 folders of images but 1 of annotations"), std::string::npos) << unpaired.output;
  // A pair that matches nothing (the images given as their own annotations) is no set to judge.
  const CommandResult swapped = sar_run("eval thermal --images " + (dir / "day" / "images").string() + " --annotations " +
                                        (dir / "day" / "images").string());
  EXPECT_EQ(swapped.exit_code, 2) << swapped.output;
  EXPECT_NE(swapped.output.find("has an annotation (same name, .xml) in"), std::string::npos) << swapped.output;
  EXPECT_EQ(a["images_without_annotation"], 0);
}

// `sar train thermal` on a few real flights: the folds and the final model are fitted side by side,
// and how many at once changes nothing in the figures or the model.
TEST(TrainThermal, FiguresAndModelDoNotDependOnTheThreads) {
  SAR_REQUIRE_SHARED_DATA("hit-uav");
  const std::filesystem::path dir = sar::test::scratch_dir("train-thermal");
  ASSERT_GT(link_hit_uav_70m(dir), 30);
  const std::string common = train_thermal_on(dir) + " --trees 10 --folds 3 --json";
  const CommandResult one = sar_run(common + " --threads 1 --out " + (dir / "one.ubj").string());
  const CommandResult two = sar_run(common + " --threads 3 --out " + (dir / "two.ubj").string());
  ASSERT_EQ(one.exit_code, 0) << one.output;
  ASSERT_EQ(two.exit_code, 0) << two.output;
  nlohmann::json a = nlohmann::json::parse(one.output), b = nlohmann::json::parse(two.output);
  EXPECT_EQ(a["flights"], 14);
  EXPECT_EQ(a["depth"], 6);  // the shipped model's default
  EXPECT_EQ(a["folds_of"], "flight");
  EXPECT_GT(a["held_out"]["recall"].get<double>(), 0.5) << a.dump(1);
  // Everything but the file name and the timings (ms_per_image) must agree.
  for (nlohmann::json* j : {&a, &b}) {
    j->erase("model");
    for (const char* part : {"filters_only", "held_out", "held_out_nested"}) (*j)[part].erase("ms_per_image");
  }
  EXPECT_EQ(a, b);
  EXPECT_EQ(sar::test::read_text(dir / "one.ubj"), sar::test::read_text(dir / "two.ubj"));

  // The written threshold is the one set on the held-out scores for 3 false/img (the default),
  // and the held-out figures are at it; the curve at fixed rates keeps within each rate and
  // finds more the more it may raise.
  // (By night, lower when that keeps --night-recall of the night persons within the rate: the
  // next test checks that rule.)
  EXPECT_EQ(a["threshold_from"], a["threshold"] == a["threshold_night"] ? "held_out_false_rate"
                                                                       : "held_out_false_rate_and_night_recall");
  EXPECT_LE(a["held_out"]["false_per_image"].get<double>(), 3.0) << a.dump(1);
  const auto written = sar::detection::RegionModel::load(dir / "one.ubj");
  EXPECT_DOUBLE_EQ(written.threshold(false), a["threshold"].get<double>());
  EXPECT_DOUBLE_EQ(written.threshold(true), a["threshold_night"].get<double>());
  ASSERT_EQ(a["held_out_at_false_rate"].size(), 4u) << a.dump(1);  // at 3, 5, 10 and 15 false/img
  EXPECT_EQ(a["held_out_at_false_rate"][0]["false_per_image_at_most"], 3.0);
  double last_recall = 0;
  for (const auto& t : a["held_out_at_false_rate"]) {
    EXPECT_LE(t["false_per_image"].get<double>(), t["false_per_image_at_most"].get<double>()) << t.dump();
    EXPECT_GE(t["recall"].get<double>(), last_recall) << t.dump();
    last_recall = t["recall"].get<double>();
  }
  // Rate 0: the threshold keeps --keep of the training persons, as the folds' sweep does.
  const CommandResult keep = sar_run(common + " --held-out-false-rate 0 --keep 0.9 --out " + (dir / "keep.ubj").string());
  ASSERT_EQ(keep.exit_code, 0) << keep.output;
  const nlohmann::json k = nlohmann::json::parse(keep.output);
  EXPECT_EQ(k["threshold_from"], "keep");
  EXPECT_EQ(k["held_out"]["recall"], k["held_out_trade_off"][0]["recall"]) << k.dump(1);  // the sweep's 0.9
  EXPECT_NE(k["threshold"], a["threshold"]);
}

// `--held-out-scores` writes every region's held-out score: at the written thresholds (day and
// night) the file gives back the held-out figures, and the night threshold is the highest keeping
// --night-recall of the night persons. `--folds-of image` deals images to folds in name order, so a
// flight's neighbouring frames are in different folds; by default a flight's frames share one.
TEST(TrainThermal, HeldOutScoresGiveBackTheFiguresAndFoldsHoldFlightsOrImages) {
  SAR_REQUIRE_SHARED_DATA("hit-uav");
  const std::filesystem::path dir = sar::test::scratch_dir("train-thermal-scores");
  ASSERT_GT(link_hit_uav_70m(dir), 30);
  // At 9.5 false/img, where these few flights and small trees can pay for a night share.
  const std::string common = train_thermal_on(dir) + " --trees 10 --depth 2 --held-out-false-rate 9.5 --json --out " +
                             (dir / "m.ubj").string();
  for (const std::string folds_of : {"flight", "image"}) {
    SCOPED_TRACE(folds_of);
    const std::filesystem::path csv = dir / (folds_of + ".csv");
    // 0.82: more than one threshold gives these few flights and small trees (about 0.78-0.82 at 9.5
    // false/img), and what lowering the night one can pay for within the rate (0.92 is not).
    const CommandResult r = sar_run(common + " --folds 3 --night-recall 0.82 --folds-of " + folds_of +
                                    " --held-out-scores " + csv.string());
    ASSERT_EQ(r.exit_code, 0) << r.output;
    const nlohmann::json j = nlohmann::json::parse(r.output);
    EXPECT_EQ(j["folds_of"], folds_of);
    EXPECT_EQ(j["threshold_from"], "held_out_false_rate_and_night_recall") << j.dump(1);
    EXPECT_EQ(j["night_recall_met"], true);
    std::ifstream in(csv);
    std::string line;
    ASSERT_TRUE(std::getline(in, line));
    EXPECT_EQ(
        line,
        "image,night,altitude_m,camera_angle_deg,image_persons,fold,x_px,y_px,persons,dont_care,other,score,"
        "same_body");
    const double day_threshold = j["threshold"].get<double>(), night_threshold = j["threshold_night"].get<double>();
    EXPECT_LT(night_threshold, day_threshold);
    struct Row {
      std::string image;
      bool night = false;
      int fold = 0;
      std::vector<std::string> persons;
      bool dont_care = false;
      std::string other;            // the non-Person box it lies in, or "background"
      std::optional<double> score;  // none: the filters rejected it
      bool same_body = false;       // a stronger scored region of its image lies within 0.5 m
    };
    std::vector<Row> rows;
    std::map<std::string, int> fold_of_image;
    bool folds_agree = true;
    while (std::getline(in, line)) {
      std::vector<std::string> f;
      std::stringstream cells(line);
      for (std::string cell; std::getline(cells, cell, ',');) f.push_back(cell);
      ASSERT_EQ(f.size(), 13u) << line;
      Row row{f[0], f[1] == "1", std::stoi(f[5]), {}, f[9] == "1", f[10], std::nullopt, f[12] == "1"};
      // The centre lies in HIT-UAV's 640 x 512 frame.
      const double x_px = std::stod(f[6]), y_px = std::stod(f[7]);
      EXPECT_TRUE(x_px >= 0 && x_px < 640 && y_px >= 0 && y_px < 512) << line;
      std::stringstream persons(f[8]);
      for (std::string p; std::getline(persons, p, ';');) row.persons.push_back(f[0] + "/" + p);
      if (!f[11].empty()) row.score = std::stod(f[11]);
      folds_agree &= fold_of_image.emplace(row.image, row.fold).first->second == row.fold;
      rows.push_back(std::move(row));
    }
    EXPECT_TRUE(folds_agree) << "an image's regions are in one fold";
    EXPECT_TRUE(std::none_of(rows.begin(), rows.end(), [](const Row& r) { return r.same_body && !r.score; }));
    EXPECT_GT(std::count_if(rows.begin(), rows.end(), [](const Row& r) { return r.score.has_value(); }), 100);
    // The CSV's figures when a region of fold f by day or night is kept at threshold(f, night),
    // over the folds `use` holds.
    struct Figures {
      std::set<std::string> found, night_found;
      int false_candidates = 0;
      std::map<std::string, int> false_on;  // by the box they lie in, as the JSON's false_on
    };
    auto replay = [&](const std::function<double(int, bool)>& threshold, const std::function<bool(int)>& use) {
      Figures out;
      for (const Row& r : rows) {
        if (!use(r.fold) || !r.score || *r.score < threshold(r.fold, r.night) || r.same_body) continue;
        for (const auto& p : r.persons) {
          out.found.insert(p);
          if (r.night) out.night_found.insert(p);
        }
        out.false_candidates += r.persons.empty() && !r.dont_care;
        if (r.persons.empty()) ++out.false_on[r.dont_care ? "DontCare" : r.other];
      }
      return out;
    };
    auto every = [](int) { return true; };
    const Figures shipped = replay([&](int, bool night) { return night ? night_threshold : day_threshold; }, every);
    const nlohmann::json& held = j["held_out"];
    EXPECT_DOUBLE_EQ(static_cast<double>(shipped.found.size()) / held["persons"].get<double>(), held["recall"].get<double>());
    EXPECT_DOUBLE_EQ(shipped.false_candidates / held["images"].get<double>(), held["false_per_image"].get<double>());
    EXPECT_LE(held["false_per_image"].get<double>(), 9.5);
    EXPECT_EQ(nlohmann::json(shipped.false_on), held["false_on"]);
    // The night threshold keeps the share, and the next score up would not.
    // (Night persons: those found over the recall, as the JSON counts them; some lie in no region.)
    ASSERT_GT(shipped.night_found.size(), 20u);
    const double night_persons = static_cast<double>(shipped.night_found.size()) / held["recall_night"].get<double>();
    EXPECT_GE(held["recall_night"].get<double>(), 0.82) << held.dump(1);
    const Figures above = replay(
        [&](int, bool night) { return night ? std::nextafter(night_threshold, std::numeric_limits<double>::infinity()) : day_threshold; }, every);
    EXPECT_LT(static_cast<double>(above.night_found.size()) / night_persons, 0.82);
    // Nested: each fold judged at thresholds set on the other folds, which keep those within the rate.
    const nlohmann::json& nested = j["held_out_nested"];
    ASSERT_EQ(nested["thresholds"].size(), 3u) << nested.dump(1);
    auto nested_threshold = [&](int fold, bool night) {
      return nested["thresholds"][static_cast<std::size_t>(fold)][night ? "night" : "day"].get<double>();
    };
    const Figures judged = replay(nested_threshold, every);
    EXPECT_DOUBLE_EQ(static_cast<double>(judged.found.size()) / nested["persons"].get<double>(),
                     nested["recall"].get<double>());
    EXPECT_DOUBLE_EQ(judged.false_candidates / nested["images"].get<double>(), nested["false_per_image"].get<double>());
    for (int f = 0; f < 3; ++f) {
      const Figures others = replay([&](int, bool night) { return nested_threshold(f, night); },
                                    [&](int fold) { return fold != f; });
      const auto images = std::count_if(fold_of_image.begin(), fold_of_image.end(),
                                        [&](const auto& image) { return image.second != f; });
      EXPECT_LE(others.false_candidates / static_cast<double>(images), 9.5) << "fold " << f;
    }
    // Folds: in name order, a flight's frames (same day/night, altitude and angle: the name's first
    // three fields) follow each other; with flights they share a fold, with images the next frame
    // is in the next fold.
    std::string last_flight;
    int last_fold = -1, same = 0, pairs = 0;
    for (const auto& [image, fold] : fold_of_image) {
      const std::string flight = image.substr(0, image.find('_', image.find('_', image.find('_') + 1) + 1));
      if (flight == last_flight) {
        ++pairs;
        same += fold == last_fold;
      }
      last_flight = flight, last_fold = fold;
    }
    ASSERT_GT(pairs, 10);
    EXPECT_EQ(same, folds_of == "flight" ? pairs : 0);
  }
  // A share the rate cannot pay for: one threshold for both, and the JSON says the share was not met.
  const CommandResult unmet = sar_run(common + " --folds 3 --night-recall 0.99");
  ASSERT_EQ(unmet.exit_code, 0) << unmet.output;
  const nlohmann::json u = nlohmann::json::parse(unmet.output);
  EXPECT_EQ(u["threshold"], u["threshold_night"]);
  EXPECT_EQ(u["threshold_from"], "held_out_false_rate");
  EXPECT_EQ(u["night_recall_met"], false);
  EXPECT_LT(u["held_out"]["recall_night"].get<double>(), 0.99);
  const CommandResult no_folds = sar_run(common + " --folds 0 --held-out-scores " + (dir / "x.csv").string());
  EXPECT_EQ(no_folds.exit_code, 2) << no_folds.output;
  EXPECT_NE(no_folds.output.find("--held-out-scores"), std::string::npos) << no_folds.output;
}

// `sar bench detect`'s frames are rendered as the simulated platform renders a flight, with the
// simulator's bodies: the pipeline finds every body, classifies most, and calls no ground a body,
// so the shares it reports beside the speed measure the classifier (before they were 4 of 14).
TEST(BenchDetect, ItsBodiesAreOnesTheClassifierRecognises) {
  const CommandResult r = sar_run("bench detect --json --repetitions 2 --min-time 0.01");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto j = nlohmann::json::parse(r.output.substr(r.output.find('{')));
  double bodies = 0, classified = 0;
  for (const auto& [n, share] : j["pal"]["classified_fraction_by_bodies"].items()) {
    EXPECT_EQ(j["pal"]["found_fraction_by_bodies"][n], 1.0) << n << " bodies";
    EXPECT_EQ(j["pal"]["false_bodies_by_bodies"][n], 0) << n << " bodies";
    bodies += std::stoi(n);
    classified += std::stoi(n) * share.get<double>();
  }
  EXPECT_EQ(bodies, 14);
  EXPECT_GE(classified / bodies, 0.7) << j["pal"].dump(1);
  EXPECT_EQ(j["hires"]["found_fraction"], 1.0);
  EXPECT_GE(j["hires"]["classified_fraction"].get<double>(), 0.6) << j["hires"].dump(1);
  EXPECT_EQ(j["hires"]["false_bodies"], 0);
  EXPECT_GT(j["pal"]["pipeline_hz"].get<double>(), 0.0);
}

// `sar bench sim` renders the pairs it reports, at the thermal detector's resolution missions use.
// (Speed is what the benchmark measures, not what this test checks.)
TEST(BenchSim, ReportsPairsPerSecondAndTheDetectorResolution) {
  const CommandResult r = sar_run("bench sim --json --repetitions 2");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto j = nlohmann::json::parse(r.output.substr(r.output.find('{')));
  EXPECT_GT(j["render_pairs_per_s"].get<double>(), 0.0);
  EXPECT_GT(j["render_pairs_per_s_1_thread"].get<double>(), 0.0);
  EXPECT_EQ(j["threads"], 2);
  EXPECT_EQ(j["thermal_detector_px"], nlohmann::json::array({384, 288}));
  EXPECT_EQ(sar_run("bench sim --repetitions 1").exit_code, 2);  // a median needs two
}
