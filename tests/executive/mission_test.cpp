// `sar mission run` end to end on a small simulated search: outputs and figures, determinism,
// sensor faults, detector faults, broken plugins and malformed missions.
#include <sar/db/database.hpp>
#include <sar/detection/region_model.hpp>
#include <sar/geo/dem.hpp>
#include <sar/geo/geodesy.hpp>
#include <sar/sim/pedestrians.hpp>
#include <sar/tools/mission_eval.hpp>

#include "run_sar.hpp"
#include "small_mission.hpp"
#include "test_data.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <fstream>
#include <algorithm>
#include <functional>

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using sar::test::CommandResult;
using sar::test::sar_run;
using sar::test::SmallMission;
using sar::test::kCamera;
using sar::test::kOrigin;
using sar::test::lat_lon;
using sar::test::ring;
using sar::test::write;

std::string text_of(const fs::path& file) { return sar::test::read_text(file); }

}  // namespace

TEST(MissionRun, SmallSearchFindsTheBodiesAndWritesEveryOutput) {
  if (!sar::sim::vtest_avi()) GTEST_SKIP() << "vtest.avi not found (Debian opencv-doc)";
  SmallMission m("mission-small");
  const CommandResult r = m.run();
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (const char* f : {"report.json", "bodies.geojson", "bodies.kml", "bodies.gpx", "bodies.csv", "map.png", "map.svg",
                        "map.json", "errors.png", "saliency-uav1.sqlite", "merged.sqlite", "scan-uav1.plan",
                        "delivery-uav1.plan", "mission.log", "truth.geojson", "search-area.kml"})
    EXPECT_TRUE(fs::exists(m.dir / "out" / f)) << f;
  for (const char* f : {"saliency-uav1.sqlite", "merged.sqlite"})  // closed maps are single files
    for (const char* suffix : {"-wal", "-shm"})
      EXPECT_FALSE(fs::exists(m.dir / "out" / (std::string(f) + suffix))) << f << suffix;
  const json rep = m.report();
  EXPECT_EQ(rep["bodies_truth"], 2);
  EXPECT_EQ(rep["true_positives"], 2) << rep.dump(1);
  EXPECT_LE(rep["false_positives"].get<int>(), 1);
  EXPECT_LT(rep["geolocation"]["p95_m"].get<double>(), 3.0);
  EXPECT_GT(rep["frames_processed"].get<int>(), 500);
  EXPECT_EQ(rep["frames_dropped"], 0);
  EXPECT_EQ(rep["vehicles"][0]["detector"], "ok");
  EXPECT_GT(rep["sim_time_s"].get<double>(), 30.0);
  const json plan = json::parse(text_of(m.dir / "out" / "scan-uav1.plan"));
  EXPECT_EQ(plan["fileType"], "Plan");
  const std::string log = text_of(m.dir / "out" / "mission.log");
  for (const char* phase : {"-> take-off", "-> transit", "-> scan", "-> return", "-> land", "-> landed", "body confirmed"})
    EXPECT_NE(log.find(phase), std::string::npos) << phase;
  // The same seed gives the same mission, to the last digit of every position.
  ASSERT_EQ(m.run("again").exit_code, 0);
  EXPECT_EQ(text_of(m.dir / "out" / "bodies.csv"), text_of(m.dir / "again" / "bodies.csv"));
  EXPECT_EQ(m.report("again")["frames_processed"], rep["frames_processed"]);
  // sar eval mission recomputes the same evaluation.
  const CommandResult e = sar_run("eval mission " + (m.dir / "out").string() + " --json");
  ASSERT_EQ(e.exit_code, 0) << e.output;
  EXPECT_EQ(json::parse(e.output)["true_positives"], 2);
}

// Several seeds of one mission: a run per seed, each seed's own noise, and the table of them.
TEST(MissionSeeds, RunsEverySeedAndTabulatesTheirFigures) {
  if (!sar::sim::vtest_avi()) GTEST_SKIP() << "vtest.avi not found (Debian opencv-doc)";
  SmallMission m("mission-seeds");
  write(m.mission, m.doc);
  const fs::path out = m.dir / "seeds";
  const CommandResult r = sar_run("mission seeds " + m.mission.string() + " --out " + out.string() + " --first 4 --count 2");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("every body found in"), std::string::npos) << r.output;
  const json table = json::parse(text_of(out / "seeds.json"));
  ASSERT_EQ(table["seeds"].size(), 2u);
  int found = 0;
  for (int i = 0; i < 2; ++i) {
    const json& row = table["seeds"][i];
    EXPECT_EQ(row["seed"], 4 + i);
    const json rep = json::parse(text_of(out / ("seed-" + std::to_string(4 + i)) / "report.json"));
    EXPECT_EQ(row["true_positives"], rep["true_positives"]);
    EXPECT_EQ(row["false_positives"], rep["false_positives"]);
    EXPECT_EQ(row["mean_m"], rep["geolocation"]["mean_m"]);
    found += rep["true_positives"].get<int>();
  }
  EXPECT_EQ(table["bodies_found"], found);
  EXPECT_EQ(table["bodies_truth"], 4);
  // Another seed is other noise: the two runs place their bodies differently.
  EXPECT_NE(table["seeds"][0]["mean_m"], table["seeds"][1]["mean_m"]);
  // An output directory in use is refused before anything runs.
  EXPECT_EQ(sar_run("mission seeds " + m.mission.string() + " --out " + out.string()).exit_code, 2);
  // Seeds beyond 2^32 - 1 are refused before the first run, not after it.
  const CommandResult beyond = sar_run("mission seeds " + m.mission.string() + " --out " +
                                       (m.dir / "beyond").string() + " --first 4294967295 --count 2");
  EXPECT_EQ(beyond.exit_code, 2) << beyond.output;
  EXPECT_NE(beyond.output.find("the last seed would be 4294967296"), std::string::npos) << beyond.output;
  EXPECT_FALSE(fs::exists(m.dir / "beyond" / "seed-4294967295"));
}

// A body missed by the match radius says how far the nearest confirmed location was, and a false
// positive which body it was nearest: a position error is told apart from a detection failure.
TEST(MissionEval, UnmatchedPointsNameTheirNearestCounterpart) {
  if (!sar::sim::vtest_avi()) GTEST_SKIP() << "vtest.avi not found (Debian opencv-doc)";
  SmallMission m("mission-eval-nearest");
  ASSERT_EQ(m.run().exit_code, 0);
  const json wide = sar::tools::evaluate_mission(m.dir / "out", 5.0);
  ASSERT_EQ(wide["true_positives"], 2) << wide.dump(1);
  double smallest_m = 1e9;
  for (const auto& b : wide["bodies"]) smallest_m = std::min(smallest_m, b["error_m"].get<double>());
  // A radius below every error: nothing matches, each body's nearest location is its own estimate.
  const double radius_m = 0.5 * smallest_m;
  const json narrow = sar::tools::evaluate_mission(m.dir / "out", radius_m);
  EXPECT_EQ(narrow["true_positives"], 0);
  EXPECT_EQ(narrow["missed"], 2);
  int within_two_radii = 0;
  for (std::size_t i = 0; i < 2; ++i) {
    const json& b = narrow["bodies"][i];
    EXPECT_FALSE(b["found"].get<bool>());
    EXPECT_NEAR(b["nearest_location_m"].get<double>(), wide["bodies"][i]["error_m"].get<double>(), 1e-9);
    within_two_radii += b["nearest_location_m"].get<double>() <= 2 * radius_m;
  }
  EXPECT_EQ(narrow["missed_confirmed_nearby"], within_two_radii);
  EXPECT_GE(within_two_radii, 1);  // the closest one is at exactly two radii
  ASSERT_GE(narrow["false_positive_locations"].size(), 2u);
  for (const auto& f : narrow["false_positive_locations"]) {
    EXPECT_TRUE(f["nearest_body"].is_string());
    EXPECT_GT(f["nearest_body_m"].get<double>(), radius_m);
  }
}

// The learned thermal check (data/models, trained on real HIT-UAV footage) in a mission: loaded by
// the detector plugin from the mission's detection.thermal_model, behind the filters it was trained with.
TEST(MissionRun, TheThermalModelOfTheMissionIsUsedByTheDetector) {
  if (!sar::sim::vtest_avi()) GTEST_SKIP() << "vtest.avi not found (Debian opencv-doc)";
  SmallMission m("mission-thermal-model");
  const fs::path models = fs::path(SAR_SOURCE_DIR) / "data" / "models";
  m.doc["detection"]["thermal_model"] = (models / "hit-uav-person.ubj").string();
  m.doc["detection"]["thermal"] = json::parse(text_of(models / "hit-uav-thermal.json"));
  const CommandResult r = m.run();
  ASSERT_EQ(r.exit_code, 0) << r.output;
  // Measured: both bodies, no false positive (a model of real footage keeps rendered bodies).
  EXPECT_EQ(m.report()["true_positives"], 2) << m.report().dump(1);
  EXPECT_LE(m.report()["false_positives"].get<int>(), 1);
  // The same model with a day threshold nothing reaches: no candidate survives, so no body is found.
  sar::detection::RegionModel strict = sar::detection::RegionModel::load(models / "hit-uav-person.ubj");
  strict.set_thresholds(1e9, -1e9);
  strict.save(m.dir / "strict.ubj");
  m.doc["detection"]["thermal_model"] = "strict.ubj";  // relative to the mission file
  ASSERT_EQ(m.run("strict").exit_code, 0);
  EXPECT_EQ(m.report("strict")["true_positives"], 0);
  EXPECT_EQ(m.report("strict")["false_positives"], 0);
  // The mission says it flies at night (detection.thermal.night): the model's night threshold,
  // which everything reaches, applies, and the bodies are found again.
  m.doc["detection"]["thermal"]["night"] = true;
  ASSERT_EQ(m.run("strict-night").exit_code, 0);
  EXPECT_EQ(m.report("strict-night")["true_positives"], 2) << m.report("strict-night").dump(1);
}

// A hill under the same search (6 m high, over the bodies), the world's terrain a GeoTIFF: the
// detector on the flat ground of its home still finds the bodies, placed metres off; given the
// same GeoTIFF as its terrain, it ray-casts every candidate onto the hill and places them closer.
TEST(MissionRun, OnAHillTheDemPlacesTheBodiesWhereFlatGroundDoesNot) {
  if (!sar::sim::vtest_avi()) GTEST_SKIP() << "vtest.avi not found (Debian opencv-doc)";
  SmallMission m("mission-terrain");
  std::vector<double> up;
  for (int r = 0; r < 31; ++r)
    for (int c = 0; c < 31; ++c) {
      const double n = -50 + 5.0 * r, e = -50 + 5.0 * c;
      up.push_back(6.0 * std::exp(-((n - 16) * (n - 16) + (e - 18) * (e - 18)) / (2 * 14.0 * 14.0)));
    }
  const sar::geo::TerrainGrid hill({-50, -50}, 5.0, 31, 31, up);
  sar::geo::save_dem_geotiff(m.dir / "hill.tif", hill, sar::geo::LocalFrame(kOrigin));
  json world = json::parse(text_of(m.world));
  world["terrain"] = {{"type", "dem"}, {"file", "hill.tif"}};
  write(m.world, world);
  const CommandResult flat = m.run("flat");
  ASSERT_EQ(flat.exit_code, 0) << flat.output;
  m.doc["terrain"] = {{"file", "hill.tif"}};
  const CommandResult dem = m.run("dem");
  ASSERT_EQ(dem.exit_code, 0) << dem.output;
  const json on_flat = m.report("flat"), on_dem = m.report("dem");
  EXPECT_EQ(on_dem["true_positives"], 2) << on_dem.dump(1);
  EXPECT_LE(on_dem["false_positives"].get<int>(), 1);
  EXPECT_LT(on_dem["geolocation"]["max_m"].get<double>(), 3.0);
  if (on_flat["true_positives"] == 2) {
    EXPECT_LT(on_dem["geolocation"]["mean_m"].get<double>(), on_flat["geolocation"]["mean_m"].get<double>());
  }
  std::cout << "on the hill: flat ground found " << on_flat["true_positives"] << " (mean "
            << on_flat["geolocation"]["mean_m"] << " m), the DEM " << on_dem["true_positives"] << " (mean "
            << on_dem["geolocation"]["mean_m"] << " m, max " << on_dem["geolocation"]["max_m"] << " m)\n";
  EXPECT_EQ(on_dem["terrain"].get<std::string>().find("hill.tif") == std::string::npos, false);
}

// A DEM in feet (the ground 137 m above the homes) dropped every frame as seen from below the
// ground, and the mission reported 0 of 1 found with exit 0. It is refused before take-off.
TEST(MissionRun, ATerrainFarFromTheHomesIsRefusedBeforeTakeOff) {
  SmallMission m("mission-terrain-feet");
  const sar::geo::TerrainGrid feet({-50, -50}, 5.0, 31, 31, std::vector<double>(31 * 31, 137.0));
  sar::geo::save_dem_geotiff(m.dir / "feet.tif", feet, sar::geo::LocalFrame(kOrigin));
  m.doc["terrain"] = {{"file", "feet.tif"}};
  const CommandResult r = m.run();
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("mission.vehicles[0].home: 137 m below the ground of terrain.file"),
            std::string::npos)
      << r.output;
  EXPECT_FALSE(fs::exists(m.dir / "out" / "report.json"));
}

TEST(MissionRun, SensorFaultsSkipFramesAndCreateNothingFromInvalidStates) {
  if (!sar::sim::vtest_avi()) GTEST_SKIP() << "vtest.avi not found (Debian opencv-doc)";
  SmallMission m("mission-faults");
  // Take-off to 30 m takes 15 s; the scan runs from about 18 s to beyond 70 s.
  m.doc["platform"]["config"]["faults"] = {
      {{"kind", "nan_attitude"}, {"start_s", 24.0}, {"duration_s", 2.0}},
      {{"kind", "gps_dropout"}, {"start_s", 30.0}, {"duration_s", 10.0}},
      {{"kind", "time_backwards"}, {"start_s", 44.0}, {"duration_s", 1.0}, {"jump_s", 2.0}},
      {{"kind", "corrupt_frame"}, {"start_s", 48.0}, {"duration_s", 0.2}},
      {{"kind", "drop_frames"}, {"start_s", 52.0}, {"duration_s", 10.0}, {"fraction", 0.3}}};
  const CommandResult r = m.run();
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json rep = m.report();
  const json reasons = rep["vehicles"][0]["drop_reasons"];
  ASSERT_TRUE(reasons.contains("invalid state")) << reasons.dump();
  EXPECT_NEAR(reasons["invalid state"].get<double>(), 12 * 25, 3) << reasons.dump();  // 2 s + 10 s at 25 Hz
  ASSERT_TRUE(reasons.contains("timestamp")) << reasons.dump();
  EXPECT_NEAR(reasons["timestamp"].get<double>(), 25, 2) << reasons.dump();  // 1 s of frames 2 s late
  ASSERT_TRUE(reasons.contains("detector")) << reasons.dump();
  EXPECT_EQ(reasons["detector"], 5) << reasons.dump();  // 0.2 s of truncated frames
  ASSERT_TRUE(reasons.contains("no frame")) << reasons.dump();
  EXPECT_NEAR(reasons["no frame"].get<double>(), 0.3 * 250, 25) << reasons.dump();
  EXPECT_EQ(rep["vehicles"][0]["detector"], "ok");
  const auto db = sar::db::Database::open_existing(m.dir / "out" / "saliency-uav1.sqlite", {.read_only = true});
  EXPECT_EQ(db.query_int("SELECT count(*) FROM observations WHERE (t_s >= 24 AND t_s < 26) OR (t_s >= 30 AND t_s < 40)"), 0);
  EXPECT_GT(db.query_int("SELECT count(*) FROM observations"), 100);
  // The faults cost a body some of its frames, but nothing false comes of them.
  EXPECT_EQ(rep["false_positives"], 0) << rep.dump(1);
}

TEST(MissionRun, ADetectorThrowingOnOneFrameCostsThatFrame) {
  if (!sar::sim::vtest_avi()) GTEST_SKIP() << "vtest.avi not found (Debian opencv-doc)";
  SmallMission m("mission-throw");
  m.use_test_plugins();
  m.doc["detector"] = {{"plugin", "faulty_detector"}, {"config", {{"throw_on_call", 10}}}};
  const CommandResult r = m.run();
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json rep = m.report();
  EXPECT_EQ(rep["frames_dropped"], 1);
  EXPECT_EQ(rep["vehicles"][0]["detector"], "ok");
  EXPECT_GT(rep["frames_processed"].get<int>(), 500);
  EXPECT_NE(text_of(m.dir / "out" / "mission.log").find("thrown on call 10"), std::string::npos);
}

TEST(MissionRun, ADetectorFailingEveryFrameIsMarkedFailedAndTheMissionGoesOn) {
  if (!sar::sim::vtest_avi()) GTEST_SKIP() << "vtest.avi not found (Debian opencv-doc)";
  SmallMission m("mission-fail");
  m.use_test_plugins();
  m.doc["detector"] = {{"plugin", "faulty_detector"}, {"config", {{"fail_always", true}}}};
  const CommandResult r = m.run();
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json rep = m.report();
  EXPECT_EQ(rep["vehicles"][0]["detector"], "failed");
  EXPECT_NE(rep["vehicles"][0]["detector_failure"].get<std::string>().find("failing every frame"), std::string::npos);
  EXPECT_EQ(rep["frames_processed"], 0);
  EXPECT_EQ(rep["frames_dropped"], rep["frames_recorded"]);
  EXPECT_NE(text_of(m.dir / "out" / "mission.log").find("-> landed"), std::string::npos);
}

// A detector set for 16-bit frames over a platform sending 8-bit ones refuses every frame: the
// mission searched nothing, which is no "0 found, detector ok" (exit 0 before), but exit 2 with
// the reason, the outputs kept.
TEST(MissionRun, ADetectorRefusingEveryFrameIsAnErrorNamingTheReason) {
  if (!sar::sim::vtest_avi()) GTEST_SKIP() << "vtest.avi not found (Debian opencv-doc)";
  SmallMission m("mission-refused");
  m.doc["detection"]["encoding"] = "radiometric16";
  const CommandResult r = m.run();
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("the detector refused all"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("16-bit"), std::string::npos) << r.output;
  const json rep = m.report();
  EXPECT_EQ(rep["frames_processed"], 0);
  EXPECT_GT(rep["frames_dropped"].get<int>(), 0);
}

TEST(MissionRun, BrokenPluginsAreRefusedNamingTheFile) {
  SmallMission m("mission-broken");
  m.use_test_plugins();
  {
    std::ofstream(fs::path(SAR_TEST_PLUGIN_DIR) / "not_a_plugin.so") << "this is text, not a shared object\n";
  }
  const std::pair<const char*, const char*> cases[] = {{"bad_version", "ABI version 999"},
                                                       {"null_function", "detector.process_frame is null"},
                                                       {"no_entry", "no sar_plugin_entry symbol"},
                                                       {"not_a_plugin", "not a loadable plugin"},
                                                       {"sim_platform", "is a platform"},
                                                       {"missing_plugin", "not found in"}};
  for (const auto& [name, reason] : cases) {
    m.doc["detector"] = {{"plugin", name}};
    const CommandResult r = m.run();
    EXPECT_EQ(r.exit_code, 2) << name << ": " << r.output;
    EXPECT_NE(r.output.find(reason), std::string::npos) << name << ": " << r.output;
    if (std::string(name) != "missing_plugin") {
      EXPECT_NE(r.output.find(std::string(name) + ".so"), std::string::npos) << r.output;
    }
    EXPECT_FALSE(fs::exists(m.dir / "out")) << name;
  }
  // A plugin file anyone may overwrite is refused.
  const fs::path open_dir = m.dir / "open-plugins";
  fs::create_directories(open_dir);
  fs::copy_file(fs::path(SAR_TEST_PLUGIN_DIR) / "faulty_detector.so", open_dir / "faulty_detector.so");
  fs::permissions(open_dir / "faulty_detector.so", fs::perms::others_write, fs::perm_options::add);
  m.doc["plugin_dirs"] = {open_dir.string(), SAR_PLUGIN_DIR};
  m.doc["detector"] = {{"plugin", "faulty_detector"}};
  const CommandResult ww = m.run();
  EXPECT_EQ(ww.exit_code, 2) << ww.output;
  EXPECT_NE(ww.output.find("writable by every user"), std::string::npos) << ww.output;
  EXPECT_FALSE(fs::exists(m.dir / "out"));

  m.doc["detector"] = {{"plugin", "body_detector"}};
  m.doc["plugin_dirs"] = {"relative/plugins"};
  const CommandResult rel = m.run();
  EXPECT_EQ(rel.exit_code, 2);
  EXPECT_NE(rel.output.find("mission.plugin_dirs[0]"), std::string::npos) << rel.output;
  EXPECT_NE(rel.output.find("relative"), std::string::npos) << rel.output;
}

// Bodies the mission did not search for count neither way: one 1.2 m beyond the area's east edge
// (in the cameras' view, so confirmed), one inside an excluded water region.
TEST(MissionEval, BodiesOutsideTheSearchCountNeitherWay) {
  if (!sar::sim::vtest_avi()) GTEST_SKIP() << "vtest.avi not found (Debian opencv-doc)";
  SmallMission m("mission-eval-unsearched");
  json world = json::parse(text_of(m.world));
  json beyond = lat_lon(12, 37.2), in_water = lat_lon(25, 5);
  beyond["id"] = "beyond";
  in_water["id"] = "in_water";
  world["bodies"].push_back(beyond);
  world["bodies"].push_back(in_water);
  write(m.world, world);
  json water = {
      {"type", "Feature"},
      {"properties", {{"kind", "water"}}},
      {"geometry", {{"type", "Polygon"}, {"coordinates", ring({{22, 2}, {22, 8}, {28, 8}, {28, 2}})}}}};
  m.doc["excluded_regions"] = {{{"type", "FeatureCollection"}, {"features", {water}}}};
  ASSERT_EQ(m.run().exit_code, 0);
  // Matched within the map's merge radius (3 m): the bodies lie 1.9 and 2.2 m from where the
  // simulated GPS bias puts them.
  const json e = sar::tools::evaluate_mission(m.dir / "out", 3.0);
  EXPECT_EQ(e["bodies_truth"], 2) << e.dump(1);
  EXPECT_EQ(e["true_positives"], 2) << e.dump(1);
  EXPECT_EQ(e["missed"], 0);
  int near_beyond = 0;
  for (const auto& l : sar::db::Database::open_existing(m.dir / "out" / "merged.sqlite", {.read_only = true})
                           .locations(sar::db::LocationStatus::confirmed))
    near_beyond += std::hypot(l.north_m - 12, l.east_m - 37.2) < 2.0;
  EXPECT_EQ(near_beyond, 1) << "the body beyond the edge was not confirmed: the test shows nothing";
  EXPECT_EQ(e["bodies_not_searched_found"], near_beyond);
  for (const auto& f : e["false_positive_locations"])
    EXPECT_GT(std::hypot(f["north_m"].get<double>() - 12, f["east_m"].get<double>() - 37.2), 2.0) << f.dump();
  // The map the evaluation drew: the two in grey with their legend row, and no red cross for the
  // location beyond the edge (red is the legend's two rows and each false positive's cross).
  const std::string svg = text_of(m.dir / "out" / "map.svg");
  auto count = [&](const std::string& what) {
    std::size_t n = 0;
    for (std::size_t at = svg.find(what); at != std::string::npos; at = svg.find(what, at + 1)) ++n;
    return n;
  };
  EXPECT_EQ(count("rgb(55%,55%,55%)"), 3u);
  EXPECT_EQ(count("rgb(90%,0%,0%)"), 2u + e["false_positives"].get<std::size_t>());
}

// A world with no body is the false-alarm test: its truth (no body) is written and evaluated.
TEST(MissionRun, AWorldWithoutBodiesCountsEveryConfirmedLocationFalse) {
  if (!sar::sim::vtest_avi()) GTEST_SKIP() << "vtest.avi not found (Debian opencv-doc)";
  SmallMission m("mission-no-bodies");
  json world = json::parse(text_of(m.world));
  world["bodies"] = json::array();
  write(m.world, world);
  const CommandResult r = m.run();
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json rep = m.report();
  EXPECT_EQ(rep["bodies_truth"], 0) << rep.dump(1);
  EXPECT_EQ(rep["true_positives"], 0);
  EXPECT_EQ(rep["missed"], 0);
  const json bodies = json::parse(text_of(m.dir / "out" / "bodies.geojson"));
  EXPECT_EQ(rep["false_positives"].get<std::size_t>(), bodies["features"].size());
  EXPECT_EQ(json::parse(text_of(m.dir / "out" / "truth.geojson"))["features"].size(), 0u);
}

// A helicopter far from a small area is given none of it (the near one covers it sooner): it stays
// on the ground, says so, and the mission flies the rest (it crashed on the empty route before).
TEST(MissionRun, AVehicleThePlanGivesNoLinesStaysOnTheGround) {
  if (!sar::sim::vtest_avi()) GTEST_SKIP() << "vtest.avi not found (Debian opencv-doc)";
  SmallMission m("mission-idle-vehicle");
  json far = m.doc["vehicles"][0];
  far["id"] = "far";
  far["home"] = lat_lon(-8000, 0);
  far["home"]["alt_m"] = kOrigin.alt_m;
  m.doc["vehicles"].push_back(far);
  const CommandResult r = m.run();
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json rep = m.report();
  EXPECT_EQ(rep["true_positives"], 2) << rep.dump(1);
  ASSERT_EQ(rep["vehicles"].size(), 1u) << rep["vehicles"].dump();
  const std::string log = text_of(m.dir / "out" / "mission.log");
  EXPECT_NE(log.find("far: no scan lines"), std::string::npos) << log;
}

// The simulator flies what the world allows: a wall one post wide across the area (between any two
// points 5 m apart on a leg), and a home 20 m above the world's flat ground, are refused by vehicle.
TEST(MissionRun, ARouteThroughAThinWallOrAHomeOffTheGroundIsRefused) {
  SmallMission m("mission-world-ground");
  const json flat_world = json::parse(text_of(m.world));
  json walled = flat_world;
  const int rows = 71, cols = 81;  // 1 m posts from north -20, east -20
  std::vector<double> up(rows * cols, 0.0);
  for (int r = 0; r < rows; ++r) up[static_cast<std::size_t>(r * cols + 37)] = 60.0;  // east 17
  for (int c = 0; c < cols; ++c) up[static_cast<std::size_t>(35 * cols + c)] = 60.0;  // north 15
  walled["terrain"] = {{"type", "grid"},
                       {"south_west_north_m", -20},
                       {"south_west_east_m", -20},
                       {"spacing_m", 1},
                       {"rows", rows},
                       {"cols", cols},
                       {"heights_m", up}};
  write(m.world, walled);
  const CommandResult wall = m.run();
  EXPECT_EQ(wall.exit_code, 2) << wall.output;
  EXPECT_NE(wall.output.find("vehicle uav1: its route passes 30 m below the world's ground"),
            std::string::npos)
      << wall.output;
  // A mast 1.4 m beside the home (north -6, east 0), in no cell a leg crosses: within the 2 m margin.
  json masted = walled;
  std::vector<double> mast_up(rows * cols, 0.0);
  mast_up[static_cast<std::size_t>(13 * cols + 19)] = 60.0;  // north -7, east -1
  masted["terrain"]["heights_m"] = mast_up;
  write(m.world, masted);
  const CommandResult mast = m.run();
  EXPECT_EQ(mast.exit_code, 2) << mast.output;
  EXPECT_NE(mast.output.find(
                "below the world's ground at north -7 m, east -1 m (2 m needed within 2 m of the route)"),
            std::string::npos)
      << mast.output;
  // A grid that leaves out the home (6 m south of the area): the ground it takes off from is unknown.
  json short_grid = walled;
  short_grid["terrain"]["south_west_north_m"] = 0;
  short_grid["terrain"]["heights_m"] = std::vector<double>(rows * cols, 0.0);
  write(m.world, short_grid);
  const CommandResult off = m.run();
  EXPECT_EQ(off.exit_code, 2) << off.output;
  EXPECT_NE(off.output.find("vehicle uav1: its home lies outside the world's terrain"), std::string::npos)
      << off.output;
  write(m.world, flat_world);
  m.doc["vehicles"][0]["home"]["alt_m"] = kOrigin.alt_m + 20.0;
  const CommandResult high = m.run();
  EXPECT_EQ(high.exit_code, 2) << high.output;
  EXPECT_NE(high.output.find("vehicle uav1: its home is 20 m above the world's ground"), std::string::npos)
      << high.output;
  // A wind beyond the vehicle's top speed: a real one could not hold its track, the simulated one would.
  m.doc["vehicles"][0]["home"]["alt_m"] = kOrigin.alt_m;
  m.doc["vehicles"][0]["max_speed_mps"] = 10.0;
  json gale = flat_world;
  gale["wind"] = {{"speed_mps", 12.5}};
  write(m.world, gale);
  const CommandResult blown = m.run();
  EXPECT_EQ(blown.exit_code, 2) << blown.output;
  EXPECT_NE(
      blown.output.find("vehicle uav1: the world's wind (12.5 m/s) is beyond its max_speed_mps (10 m/s)"),
      std::string::npos)
      << blown.output;
}

TEST(MissionRun, MalformedMissionsExitWith2NamingTheKeyAndWriteNothing) {
  SmallMission m("mission-malformed");
  const json good = m.doc;
  const std::vector<std::pair<std::function<void(json&)>, std::string>> cases = {
      {[](json& d) { d["colour"] = "blue"; }, "mission.colour: unknown key"},
      {[](json& d) { d["vehicles"][0]["altitude_m"] = "high"; }, "vehicles[0].altitude_m"},
      {[](json& d) { d["vehicles"][0]["altitude_m"] = -5.0; }, "vehicles[0].altitude_m"},
      {[](json& d) { d["vehicles"][0]["thermal_camera"] = "/no/such/camera.yaml"; },
       "vehicles[0].thermal_camera"},
      {[](json& d) { d.erase("origin"); }, "mission.origin: missing"},
      {[](json& d) { d["name"] = std::string("search\0two", 10); },
       "mission.name: 'search?two' is not a name"},
      {[](json& d) { d["name"] = std::string(100000, 'n'); }, "mission.name: 'nnnn"},
      {[](json& d) { d["name"] = ""; }, "mission.name: '' is not a name"},
      {[](json& d) { d["search_area"] = "missing-area.geojson"; }, "mission.search_area"},
      {[](json& d) { d["search_area"] = "/tmp"; }, "mission.search_area: /tmp: is a directory, not a file"},
      {[](json& d) { d["search_area"] = "/dev/zero"; }, "mission.search_area: /dev/zero: not a regular file"},
      {[](json& d) { d["platform"]["config"]["world"] = "/dev/zero"; },
       "world: /dev/zero: not a regular file"},
      {[](json& d) {
         d["vehicles"][0]["ptu"] = {{"tilt_deg", 30}};
       },
       "vehicles[0].ptu.tilt_deg"},
      {[](json& d) { d["platform"]["config"]["world"] = "no-world.json"; }, "world"},
      {[](json& d) {
         d["platform"]["config"]["faults"] = {{{"kind", "meteor"}}};
       },
       "faults[0].kind"},
      {[](json& d) {
         d["platform"]["config"]["render"] = {{"profile", "blurry"}};
       },
       "render.profile"},
      {[](json& d) { d["detection"]["thermal"]["contrast"] = 3; }, "thermal.contrast: unknown key"},
      {[](json& d) { d["saliency"]["p_body_threshold"] = 2.0; }, "saliency.p_body_threshold"},
      {[](json& d) { d["saliency"]["merge_radius_m"] = 0.01; }, "saliency.merge_radius_m: 0.01"},
      {[](json& d) { d["saliency"]["min_observation_s"] = 0; }, "saliency.min_observation_s"},
      {[](json& d) {
         d["scan"] = {{"min_observation_s", 5}};
       },
       "scan.min_observation_s: the minimum observation time is saliency.min_observation_s"},
      {[](json& d) { d["detection"]["thermal_model"] = "no-model.ubj"; }, "detection.thermal_model"},
      {[](json& d) { d["detection"]["thermal_model"] = "world.json"; }, "thermal_model: "},
      // Water over the whole area: flown in full, nothing could be found there.
      {[](json& d) {
         json water = {{"type", "Feature"}, {"properties", {{"kind", "water"}}}, {"geometry", d["search_area"]}};
         d["excluded_regions"] = {{{"type", "FeatureCollection"}, {"features", {water}}}};
       },
       "excluded_regions: the excluded regions cover the whole search area"},
      // Two regions drawn side by side that leave a 10 cm crack (3 m2): no room for a body either.
      {[](json& d) {
         auto water = [](const std::vector<std::pair<double, double>>& ne) {
           return json{{"type", "Feature"}, {"properties", {{"kind", "water"}}},
                       {"geometry", {{"type", "Polygon"}, {"coordinates", ring(ne)}}}};
         };
         d["excluded_regions"] = {{{"type", "FeatureCollection"},
                                   {"features", {water({{-1, -1}, {-1, 18}, {31, 18}, {31, -1}}),
                                                 water({{-1, 18.1}, {-1, 37}, {31, 37}, {31, 18.1}})}}}};
       },
       "excluded_regions: the excluded regions cover the whole search area"},
      // A supply base inside a no-fly zone: the scan flew, then no delivery could leave it. The
      // zone is named: an operator with many drawn needs to know which one to move.
      {[](json& d) {
         json zone = {{"type", "Feature"},
                      {"properties", {{"kind", "no_fly"}, {"name", "airfield"}}},
                      {"geometry",
                       {{"type", "Polygon"},
                        {"coordinates", ring({{-30, -30}, {-30, -20}, {-20, -20}, {-20, -30}})}}}};
         d["excluded_regions"] = {{{"type", "FeatureCollection"}, {"features", {zone}}}};
         json base = lat_lon(-25, -25);
         base["alt_m"] = kOrigin.alt_m;
         d["delivery"] = {{"base", base}};
       },
       "mission.excluded_regions[0]: feature 0 ('airfield'): no delivery could take off from it"},
      // A home in one: named too, before the planner refuses the union of them all.
      {[](json& d) {
         json other = {
             {"type", "Feature"},
             {"properties", {{"kind", "no_fly"}}},
             {"geometry",
              {{"type", "Polygon"}, {"coordinates", ring({{40, 40}, {40, 50}, {50, 50}, {50, 40}})}}}};
         json zone = {
             {"type", "Feature"},
             {"properties", {{"kind", "no_fly"}, {"name", "helipad"}}},
             {"geometry",
              {{"type", "Polygon"}, {"coordinates", ring({{-10, -4}, {-10, 4}, {-2, 4}, {-2, -4}})}}}};
         d["excluded_regions"] = {{{"type", "FeatureCollection"}, {"features", {other, zone}}}};
       },
       "mission.excluded_regions[0]: feature 1 ('helipad'): it could not take off"},
  };
  for (const auto& [mutate, expected] : cases) {
    m.doc = good;
    mutate(m.doc);
    const CommandResult r = m.run();
    EXPECT_EQ(r.exit_code, 2) << expected << ": " << r.output;
    EXPECT_NE(r.output.find(expected), std::string::npos) << expected << ": " << r.output;
    EXPECT_FALSE(fs::exists(m.dir / "out")) << expected;
  }
  std::ofstream(m.dir / "broken.json") << "{ \"name\": ";
  const CommandResult r = sar_run("mission run " + (m.dir / "broken.json").string() + " --out " + (m.dir / "out").string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("broken.json"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(m.dir / "out"));
}

TEST(Plugins, ExportOnlyTheEntrySymbol) {
  for (const char* name : {"body_detector.so", "sim_platform.so", "replay.so"}) {
    const std::string cmd = "nm -D --defined-only " + (fs::path(SAR_PLUGIN_DIR) / name).string() + " 2>&1";
    FILE* p = popen(cmd.c_str(), "r");
    ASSERT_NE(p, nullptr);
    std::vector<std::string> symbols;
    char line[4096];
    while (fgets(line, sizeof line, p)) {
      std::string l(line);
      const auto space = l.find_last_of(' ');
      symbols.push_back(l.substr(space + 1, l.find_last_not_of("\n") - space));
    }
    ASSERT_EQ(pclose(p), 0) << cmd;
    EXPECT_EQ(symbols, std::vector<std::string>{"sar_plugin_entry"}) << name;
  }
}

namespace {

// Flies data/missions/<name>.json, which carries no detection keys (the defaults are what is
// tested), into a scratch folder; `report` is its report.json.
void fly_on_the_defaults(const std::string& name, json& report) {
  const fs::path mission = fs::path(SAR_SOURCE_DIR) / ("data/missions/" + name + ".json");
  ASSERT_FALSE(json::parse(text_of(mission)).contains("detection")) << "the defaults are what is tested";
  const fs::path out = sar::test::scratch_dir("mission-" + name) / "out";
  const CommandResult r = sar_run("mission run " + mission.string() + " --out " + out.string() + " --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  report = json::parse(text_of(out / "report.json"));
}

}  // namespace

// docs/world-format.md and docs/mission-format.md written as a new user would: another place, 14
// bodies on six covers, three helicopters, a concave area round a lake, wind 6 m/s and a GPS bias
// of 2 m a side; no detection keys, so the documented defaults fly it.
TEST(MissionRun, LakesideOnTheDocumentedDefaults) {
  if (!sar::sim::vtest_avi()) GTEST_SKIP() << "vtest.avi not found (Debian opencv-doc)";
  json rep;
  ASSERT_NO_FATAL_FAILURE(fly_on_the_defaults("lakeside", rep));
  std::cout << "lakeside:";
  for (const auto& b : rep["bodies"]) std::cout << " " << b["id"].get<std::string>() << (b["found"] ? "+" : "-");
  std::cout << "; " << rep["true_positives"] << " of 14, " << rep["false_positives"] << " false, p95 "
            << rep["geolocation"]["p95_m"] << " m\n";
  EXPECT_GE(rep["true_positives"].get<int>(), 10);
  // What is left as false is a body found beyond the 5 m match (uav1's GPS bias), never a thing.
  for (const auto& f : rep["false_positive_locations"]) EXPECT_LT(f["nearest_body_m"].get<double>(), 6.0) << f.dump();
  EXPECT_LT(rep["geolocation"]["p95_m"].get<double>(), 5.0);
}

// A scan flown too high for the colour camera to show a body as long as the colour check needs
// (about 28 px; PAL at 50 deg: at most 52 m) loses bodies silently: the operator is told before
// take-off, on stderr even when quiet and in report.json's notes, with the altitude that would do.
TEST(MissionRun, AScanTooHighForTheColourCheckIsWarnedOf) {
  if (!sar::sim::vtest_avi()) GTEST_SKIP() << "vtest.avi not found (Debian opencv-doc)";
  SmallMission m("mission-too-high");
  const CommandResult low = m.run("low");
  ASSERT_EQ(low.exit_code, 0) << low.output;
  EXPECT_EQ(low.output.find("warning"), std::string::npos) << low.output;
  EXPECT_TRUE(m.report("low")["notes"].empty()) << m.report("low")["notes"].dump();
  m.doc["vehicles"][0]["altitude_m"] = 70.0;
  const CommandResult high = m.run("high");
  ASSERT_EQ(high.exit_code, 0) << high.output;
  const std::string said =
      "vehicle uav1: at 70 m its colour camera shows a 1.8 m body 21.1 px long, and the colour check "
      "confirms "
      "bodies from about 28 px: expect bodies missed; fly at most 52 m (altitude_m) or give it a longer lens";
  EXPECT_NE(high.output.find("warning: " + said), std::string::npos) << high.output;
  const json notes = m.report("high")["notes"];
  EXPECT_NE(std::find(notes.begin(), notes.end(), said), notes.end()) << notes.dump();
  // A search for a smaller body (detection.body_length_m), and a camera tilted 30 deg below the
  // horizon: the body is 60 m along the optical axis from 30 m up.
  m.doc["vehicles"][0]["altitude_m"] = 40.0;
  m.doc["detection"] = {{"body_length_m", 1.2}};
  const CommandResult child = m.run("child");
  ASSERT_EQ(child.exit_code, 0) << child.output;
  EXPECT_NE(
      child.output.find("warning: vehicle uav1: at 40 m its colour camera shows a 1.2 m body 24.7 px long"),
      std::string::npos)
      << child.output;
  EXPECT_NE(child.output.find("fly at most 35 m (altitude_m)"), std::string::npos) << child.output;
  m.doc.erase("detection");
  m.doc["vehicles"][0]["altitude_m"] = 30.0;
  m.doc["vehicles"][0]["ptu"] = {{"pan_deg", 0}, {"tilt_deg", -30}};
  const CommandResult oblique = m.run("oblique");
  ASSERT_EQ(oblique.exit_code, 0) << oblique.output;
  EXPECT_NE(oblique.output.find("shows a 1.8 m body 24.7 px long"), std::string::npos) << oblique.output;
  EXPECT_NE(oblique.output.find("fly at most 26 m (altitude_m)"), std::string::npos) << oblique.output;
}

// Two bodies on each ground cover (grass, asphalt, gravel, sand, roof, trees; 20 m patches), one
// helicopter on the defaults: every body warmer than its ground is found. On a roof (35 C in the
// table of docs/world-format.md) a body of 34 C is cooler than the ground round it, and the thermal
// stage, which looks for warmer regions (the paper's design), has nothing to find there.
TEST(MissionRun, BodiesOnEveryCoverWarmerThanItAreFound) {
  if (!sar::sim::vtest_avi()) GTEST_SKIP() << "vtest.avi not found (Debian opencv-doc)";
  json rep;
  ASSERT_NO_FATAL_FAILURE(fly_on_the_defaults("covers", rep));
  ASSERT_EQ(rep["bodies"].size(), 12u);
  int roofs = 0;
  for (const auto& b : rep["bodies"]) {
    const std::string id = b["id"].get<std::string>();
    if (id.rfind("roof", 0) == 0) {
      ++roofs;
      EXPECT_FALSE(b["found"].get<bool>())
          << id << ": found on a roof warmer than it; update docs/world-format.md";
    } else {
      EXPECT_TRUE(b["found"].get<bool>()) << id;
    }
  }
  EXPECT_EQ(roofs, 2);
  EXPECT_EQ(rep["false_positives"].get<int>(), 0);
  EXPECT_LT(rep["geolocation"]["p95_m"].get<double>(), 4.0);
}

// Ten bodies 1.5 m inside the edges of a 100 m x 60 m area, wind 10 m/s from the north with 2 m/s
// gusts: the helicopter leans about 8 deg into it and its camera's footprint moves 5.6 m downwind.
// On the routes of the full frame the north edge went unseen (of the same layout on a 120 m x 80 m
// area, 11 of 16 found; the three north-edge bodies never in view). The plan keeps the lean's shift
// in hand at the outer lines and line ends, and credits only the part of the frame the detector does.
TEST(MissionRun, BodiesOnTheEdgesOfAWindyAreaAreFound) {
  if (!sar::sim::vtest_avi()) GTEST_SKIP() << "vtest.avi not found (Debian opencv-doc)";
  json rep;
  ASSERT_NO_FATAL_FAILURE(fly_on_the_defaults("windy-edges", rep));
  ASSERT_EQ(rep["bodies"].size(), 10u);
  for (const auto& b : rep["bodies"]) EXPECT_TRUE(b["found"].get<bool>()) << b["id"];
  EXPECT_EQ(rep["false_positives"].get<int>(), 0);
  EXPECT_LT(rep["geolocation"]["p95_m"].get<double>(), 5.0);
}

// Every body and distractor is drawn into each frame that may see it: 100 000 of them slowed a
// flight to nothing. A world holds at most 1000 of each, and says so.
TEST(MissionRun, AWorldOfAHundredThousandBodiesIsRefused) {
  SmallMission m("mission-crowd");
  json world = json::parse(text_of(m.world));
  world["bodies"] = json::array();
  for (int i = 0; i < 100'000; ++i) world["bodies"].push_back(lat_lon(12, 10));
  write(m.world, world);
  const CommandResult r = m.run();
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("bodies: 100000 bodies; at most 1000"), std::string::npos) << r.output;
}
