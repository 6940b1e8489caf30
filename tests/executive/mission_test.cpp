// `sar mission run` end to end on a small simulated search: outputs and figures, determinism,
// sensor faults, detector faults, broken plugins and malformed missions.
#include <sar/db/database.hpp>
#include <sar/detection/region_model.hpp>
#include <sar/geo/geodesy.hpp>
#include <sar/sim/pedestrians.hpp>
#include <sar/tools/mission_eval.hpp>

#include "run_sar.hpp"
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

const sar::geo::Geodetic kOrigin{55.7030, 13.4050, 60.0};
const std::string kCamera = std::string(SAR_SOURCE_DIR) + "/data/cameras/pal-50deg.yaml";

json lat_lon(double north_m, double east_m) {
  const sar::geo::Geodetic g = sar::geo::LocalFrame(kOrigin).to_geodetic({north_m, east_m, 0.0});
  return {{"lat", g.lat_deg}, {"lon", g.lon_deg}};
}

json ring(const std::vector<std::pair<double, double>>& ne) {
  json r = json::array();
  for (const auto& [n, e] : ne) {
    const json p = lat_lon(n, e);
    r.push_back({p["lon"], p["lat"]});
  }
  r.push_back(r.front());
  return {r};
}

void write(const fs::path& file, const json& j) { std::ofstream(file) << j.dump(1); }

// Two persons on grass beside a gravel track, a warm car; a 30 x 36 m area flown at 30 m.
struct SmallMission {
  fs::path dir, world, mission;
  json doc;
  explicit SmallMission(const std::string& name) : dir(sar::test::scratch_dir(name)) {
    json b1 = lat_lon(12, 10), b2 = lat_lon(21, 26), car = lat_lon(6, 30);
    b1["heading_deg"] = 40;
    b2["heading_deg"] = 200;
    car["kind"] = "car";
    car["heading_deg"] = 90;
    world = dir / "world.json";
    write(world, {{"origin", {{"lat", kOrigin.lat_deg}, {"lon", kOrigin.lon_deg}, {"alt_m", kOrigin.alt_m}}},
                  {"ground_cover",
                   {{{"class", "gravel"}, {"polygon", {{"type", "Polygon"}, {"coordinates", ring({{-10, 17}, {-10, 20}, {40, 20}, {40, 17}})}}}}}},
                  {"bodies", {b1, b2}},
                  {"distractors", {car}},
                  {"seed", 3}});
    json home = lat_lon(-6, 0);
    home["alt_m"] = kOrigin.alt_m;
    doc = {{"name", name},
           {"origin", {{"lat", kOrigin.lat_deg}, {"lon", kOrigin.lon_deg}, {"alt_m", kOrigin.alt_m}}},
           {"search_area", {{"type", "Polygon"}, {"coordinates", ring({{0, 0}, {0, 36}, {30, 36}, {30, 0}})}}},
           {"vehicles",
            {{{"id", "uav1"},
              {"home", home},
              {"altitude_m", 30.0},
              {"thermal_camera", kCamera},
              {"colour_camera", kCamera},
              {"colour_offset_m", {0.0, 0.12, 0.0}}}}},
           {"detection", {{"thermal", {{"contrast_sigma", 5.0}}}, {"classifier", {{"min_neighbors", 0}, {"scale_factor", 1.1}}}}},
           {"platform", {{"plugin", "sim_platform"}, {"config", {{"world", "world.json"}}}}},
           {"detector", {{"plugin", "body_detector"}, {"config", {{"footprint_margin_m", 2.0}}}}},
           {"delivery", {{"base", home}}}};
    mission = dir / "mission.json";
  }
  CommandResult run(const std::string& out = "out") {
    write(mission, doc);
    return sar_run("mission run " + mission.string() + " --out " + (dir / out).string() + " --quiet");
  }
  json report(const std::string& out = "out") const {
    std::ifstream in(dir / out / "report.json");
    return json::parse(in);
  }
  void use_test_plugins() { doc["plugin_dirs"] = {SAR_TEST_PLUGIN_DIR, SAR_PLUGIN_DIR}; }
};

std::string text_of(const fs::path& file) { return sar::test::read_text(file); }

}  // namespace

TEST(MissionRun, SmallSearchFindsTheBodiesAndWritesEveryOutput) {
  if (!sar::sim::vtest_avi()) GTEST_SKIP() << "vtest.avi not found (Debian opencv-doc)";
  SmallMission m("mission-small");
  const CommandResult r = m.run();
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (const char* f : {"report.json", "bodies.geojson", "bodies.kml", "bodies.csv", "map.png", "errors.png",
                        "saliency-uav1.sqlite", "merged.sqlite", "scan-uav1.plan", "delivery-uav1.plan", "mission.log",
                        "truth.geojson"})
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
  m.doc["detection"]["thermal_model"] = (models / "hit-uav-person.yml.gz").string();
  m.doc["detection"]["thermal"] = json::parse(text_of(models / "hit-uav-thermal.json"));
  const CommandResult r = m.run();
  ASSERT_EQ(r.exit_code, 0) << r.output;
  // Measured: both bodies, no false positive (a model of real footage keeps rendered bodies).
  EXPECT_EQ(m.report()["true_positives"], 2) << m.report().dump(1);
  EXPECT_LE(m.report()["false_positives"].get<int>(), 1);
  // The same model with a day threshold nothing reaches: no candidate survives, so no body is found.
  sar::detection::RegionModel strict = sar::detection::RegionModel::load(models / "hit-uav-person.yml.gz");
  strict.set_thresholds(1e9, -1e9);
  strict.save(m.dir / "strict.yml.gz");
  m.doc["detection"]["thermal_model"] = "strict.yml.gz";  // relative to the mission file
  ASSERT_EQ(m.run("strict").exit_code, 0);
  EXPECT_EQ(m.report("strict")["true_positives"], 0);
  EXPECT_EQ(m.report("strict")["false_positives"], 0);
  // The mission says it flies at night (detection.thermal.night): the model's night threshold,
  // which everything reaches, applies, and the bodies are found again.
  m.doc["detection"]["thermal"]["night"] = true;
  ASSERT_EQ(m.run("strict-night").exit_code, 0);
  EXPECT_EQ(m.report("strict-night")["true_positives"], 2) << m.report("strict-night").dump(1);
}

TEST(MissionRun, OnTerrainTheFlatGroundDetectorStillFindsTheBodies) {
  // A height grid under the same search (a slope of 5 % to the east and a 2 m rise in the north),
  // rendered by ray casting; the detector keeps the paper's flat-ground assumption, so the terrain
  // is one more error source (PAPER-NOTES: the flat-ground assumption against true terrain).
  if (!sar::sim::vtest_avi()) GTEST_SKIP() << "vtest.avi not found (Debian opencv-doc)";
  SmallMission m("mission-terrain");
  json world = json::parse(text_of(m.world));
  json heights = json::array();
  for (int r = 0; r < 27; ++r)
    for (int c = 0; c < 27; ++c) heights.push_back(0.05 * 5.0 * c + 2.0 * std::max(0.0, std::min(1.0, (5.0 * r - 60.0) / 40.0)));
  world["terrain"] = {{"type", "grid"}, {"south_west_north_m", -50.0}, {"south_west_east_m", -50.0},
                      {"spacing_m", 5.0}, {"rows", 27}, {"cols", 27}, {"heights_m", heights}};
  write(m.world, world);
  const CommandResult r = m.run();
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json rep = m.report();
  EXPECT_EQ(rep["true_positives"], 2) << rep.dump(1);
  EXPECT_LE(rep["false_positives"].get<int>(), 1);
  EXPECT_LT(rep["geolocation"]["max_m"].get<double>(), 4.0);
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

TEST(MissionRun, MalformedMissionsExitWith2NamingTheKeyAndWriteNothing) {
  SmallMission m("mission-malformed");
  const json good = m.doc;
  const std::vector<std::pair<std::function<void(json&)>, std::string>> cases = {
      {[](json& d) { d["colour"] = "blue"; }, "mission.colour: unknown key"},
      {[](json& d) { d["vehicles"][0]["altitude_m"] = "high"; }, "vehicles[0].altitude_m"},
      {[](json& d) { d["vehicles"][0]["altitude_m"] = -5.0; }, "vehicles[0].altitude_m"},
      {[](json& d) { d["vehicles"][0]["thermal_camera"] = "/no/such/camera.yaml"; }, "vehicles[0].thermal_camera"},
      {[](json& d) { d.erase("origin"); }, "mission.origin: missing"},
      {[](json& d) { d["search_area"] = "missing-area.geojson"; }, "mission.search_area"},
      {[](json& d) { d["vehicles"][0]["ptu"] = {{"tilt_deg", 30}}; }, "vehicles[0].ptu.tilt_deg"},
      {[](json& d) { d["platform"]["config"]["world"] = "no-world.json"; }, "world"},
      {[](json& d) { d["platform"]["config"]["faults"] = {{{"kind", "meteor"}}}; }, "faults[0].kind"},
      {[](json& d) { d["detection"]["thermal"]["contrast"] = 3; }, "thermal.contrast: unknown key"},
      {[](json& d) { d["saliency"]["p_body_threshold"] = 2.0; }, "saliency.p_body_threshold"},
      {[](json& d) { d["detection"]["thermal_model"] = "no-model.yml.gz"; }, "detection.thermal_model"},
      {[](json& d) { d["detection"]["thermal_model"] = "world.json"; }, "detection.thermal_model: "},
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
  for (const char* name : {"body_detector.so", "sim_platform.so"}) {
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
