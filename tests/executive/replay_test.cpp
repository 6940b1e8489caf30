// Live, replayed and post-flight runs are one path: a simulated mission recorded with --record,
// replayed through the replay platform and through `sar detect`, gives the same map; recordings
// with bad rows lose those frames and nothing else; real DJI stills go through `sar detect`.
#include <sar/db/database.hpp>
#include <sar/flight/dji.hpp>
#include <sar/geo/camera.hpp>
#include <sar/geo/dem.hpp>
#include <sar/geo/geodesy.hpp>
#include <sar/geo/projection.hpp>
#include <sar/geo/rotation.hpp>
#include <sar/sim/pedestrians.hpp>

#include "run_sar.hpp"
#include "small_mission.hpp"
#include "test_data.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <sqlite3.h>

#include <cmath>
#include <fstream>
#include <iomanip>

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using sar::test::CommandResult;
using sar::test::sar_run;
using sar::test::SmallMission;

std::vector<sar::db::Location> confirmed(const fs::path& out) {
  return sar::db::Database::open_existing(out / "merged.sqlite", {.read_only = true}).locations(sar::db::LocationStatus::confirmed);
}

// The largest distance between the two runs' confirmed bodies, matched in order of position.
double worst_difference_m(const std::vector<sar::db::Location>& a, const std::vector<sar::db::Location>& b) {
  double worst = 0;
  for (const auto& x : a) {
    double best = 1e9;
    for (const auto& y : b) best = std::min(best, std::hypot(x.north_m - y.north_m, x.east_m - y.east_m));
    worst = std::max(worst, best);
  }
  return worst;
}

json read(const fs::path& file) {
  std::ifstream in(file);
  return json::parse(in);
}

// The frames of a bad copy of a recording: a NaN, a word, a missing image, time going backwards.
fs::path spoiled_copy(const fs::path& rec, const fs::path& bad) {
  fs::copy(rec, bad, fs::copy_options::recursive);
  std::ifstream in(bad / "uav1" / "frames.csv");
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  in.close();
  EXPECT_GT(lines.size(), 60u);
  auto cells = [](const std::string& l) {
    std::vector<std::string> c;
    std::stringstream s(l);
    for (std::string x; std::getline(s, x, ',');) c.push_back(x);
    return c;
  };
  auto join = [](const std::vector<std::string>& c) {
    std::string l;
    for (std::size_t i = 0; i < c.size(); ++i) l += (i ? "," : "") + c[i];
    return l;
  };
  auto row = cells(lines[10]);
  row[8] = "nan";  // yaw_deg
  lines[10] = join(row);
  row = cells(lines[20]);
  row[3] = "north";  // lat_deg
  lines[20] = join(row);
  row = cells(lines[30]);
  fs::remove(bad / "uav1" / row[1]);  // its thermal image
  row = cells(lines[40]);
  row[0] = "0.5";  // long before its neighbours
  lines[40] = join(row);
  std::ofstream out(bad / "uav1" / "frames.csv");
  for (const auto& l : lines) out << l << "\n";
  return bad;
}

// One recording (a mission takes half a minute), replayed three ways.
TEST(Replay, ARecordedMissionReplaysAndDetectsToTheLiveMap) {
  if (!sar::sim::vtest_avi()) GTEST_SKIP() << "vtest.avi not found (Debian opencv-doc)";
  SmallMission m("replay");
  const CommandResult live_run = m.run("live", "--record " + (m.dir / "rec").string());
  ASSERT_EQ(live_run.exit_code, 0) << live_run.output;
  const json live = m.report("live");
  const auto live_bodies = confirmed(m.dir / "live");
  ASSERT_GE(live_bodies.size(), 2u);

  {
    SCOPED_TRACE("the recording is a flight in the project's format");
    const fs::path rec = m.dir / "rec" / "uav1";
    const json flight = read(rec / "flight.json");
    EXPECT_EQ(flight["format"], "sar-flight");
    EXPECT_EQ(flight["vehicle_id"], "uav1");
    EXPECT_EQ(flight["pointing"], "ptu");
    EXPECT_TRUE(fs::exists(rec / "thermal.yaml") && fs::exists(rec / "colour.yaml") && fs::exists(rec / "truth.geojson"));
    EXPECT_EQ(live["vehicles"][0]["frames_in_recording"], live["frames_recorded"]);
    std::ifstream csv(rec / "frames.csv");
    long rows = -1;  // the header
    for (std::string line; std::getline(csv, line);) ++rows;
    EXPECT_EQ(rows, live["frames_recorded"].get<long>());
    EXPECT_TRUE(fs::exists(rec / "thermal" / "000000.png"));
    EXPECT_TRUE(fs::exists(rec / "colour" / "000000.png"));
  }
  {
    SCOPED_TRACE("replayed through the replay platform: the live map");
    json doc = m.doc;
    doc["platform"] = {{"plugin", "replay"}, {"config", {{"flights", (m.dir / "rec").string()}}}};
    const fs::path mission = m.dir / "replay.json";
    sar::test::write(mission, doc);
    const CommandResult r = sar_run("mission run " + mission.string() + " --out " + (m.dir / "replayed").string() + " --quiet");
    ASSERT_EQ(r.exit_code, 0) << r.output;
    const auto replayed = confirmed(m.dir / "replayed");
    ASSERT_EQ(live_bodies.size(), replayed.size());
    EXPECT_LT(worst_difference_m(live_bodies, replayed), 1e-3);
    EXPECT_LT(worst_difference_m(replayed, live_bodies), 1e-3);
    const json rep = m.report("replayed");
    EXPECT_EQ(rep["frames_processed"], live["frames_processed"]);
    EXPECT_TRUE(rep["scan"].is_null());  // no route was flown: the recorded track was
    EXPECT_EQ(rep["true_positives"], live["true_positives"]);  // the recording keeps the truth
    EXPECT_TRUE(fs::exists(m.dir / "replayed" / "track.geojson"));
    EXPECT_FALSE(fs::exists(m.dir / "replayed" / "scan-uav1.plan"));
    // A replay has no seed to set.
    const CommandResult seeded =
        sar_run("mission run " + mission.string() + " --out " + (m.dir / "seeded").string() + " --quiet --seed 3");
    EXPECT_EQ(seeded.exit_code, 2) << seeded.output;
    EXPECT_FALSE(fs::exists(m.dir / "seeded"));
  }
  {
    SCOPED_TRACE("sar detect on the recording: the same bodies");
    const CommandResult r = sar_run("detect " + (m.dir / "rec").string() + " --out " + (m.dir / "detected").string() + " --quiet");
    ASSERT_EQ(r.exit_code, 0) << r.output;
    for (const char* f : {"report.json", "bodies.geojson", "bodies.kml", "bodies.csv", "map.png", "merged.sqlite",
                          "saliency-uav1.sqlite", "track.geojson", "cameras/uav1-thermal.yaml"})
      EXPECT_TRUE(fs::exists(m.dir / "detected" / f)) << f;
    const auto detected = confirmed(m.dir / "detected");
    ASSERT_EQ(live_bodies.size(), detected.size());
    EXPECT_LT(worst_difference_m(live_bodies, detected), 0.01);
    const json rep = m.report("detected");
    EXPECT_EQ(rep["command"], "detect");
    EXPECT_EQ(rep["frames_processed"], live["frames_processed"]);
    EXPECT_GT(rep["covered_km2"].get<double>(), 0.0005);
    EXPECT_GT(rep["stage_ms_per_frame"]["thermal"].get<double>(), 0.0);
  }
  {
    SCOPED_TRACE("bad rows are dropped frames naming the line and column; the rest stands");
    const fs::path bad = spoiled_copy(m.dir / "rec", m.dir / "bad");
    const CommandResult r = sar_run("detect " + bad.string() + " --out " + (m.dir / "bad-out").string() + " --quiet");
    ASSERT_EQ(r.exit_code, 0) << r.output;
    const json rep = m.report("bad-out");
    EXPECT_EQ(rep["frames_dropped"], 4) << rep["vehicles"][0]["drop_reasons"].dump();
    const json reasons = rep["vehicles"][0]["drop_reasons"];  // counted by kind
    EXPECT_EQ(reasons.value("no frame: bad value", 0), 2) << reasons.dump();
    EXPECT_EQ(reasons.value("no frame: missing image", 0), 1) << reasons.dump();
    EXPECT_EQ(reasons.value("no frame: time backwards", 0), 1) << reasons.dump();
    EXPECT_EQ(rep["frames_processed"].get<long>(), live["frames_processed"].get<long>() - 4);
    const std::string log = sar::test::read_text(m.dir / "bad-out" / "mission.log");
    for (const char* why : {"line 11, column yaw_deg: not finite", "line 21, column lat_deg: 'north' is not a number",
                            "missing image: frames.csv line 31", "line 41, column t_s"})
      EXPECT_NE(log.find(why), std::string::npos) << why;
    // Every body still found, where the live run put it (frames lost are four in hundreds).
    const auto got = confirmed(m.dir / "bad-out");
    ASSERT_EQ(live_bodies.size(), got.size());
    EXPECT_LT(worst_difference_m(live_bodies, got), 0.5);
  }
  {
    SCOPED_TRACE("a truth of no body is a truth: every confirmed location is a false positive");
    sar::test::write(m.dir / "rec" / "uav1" / "truth.geojson",
                     json{{"type", "FeatureCollection"}, {"features", json::array()}});
    const CommandResult r =
        sar_run("detect " + (m.dir / "rec").string() + " --out " + (m.dir / "none").string() + " --quiet");
    ASSERT_EQ(r.exit_code, 0) << r.output;
    const json rep = m.report("none");
    EXPECT_EQ(rep["bodies_truth"], 0) << rep.dump(1);
    EXPECT_EQ(rep["true_positives"], 0);
    EXPECT_EQ(rep["false_positives"].get<std::size_t>(), live_bodies.size());
    EXPECT_TRUE(fs::exists(m.dir / "none" / "truth.geojson"));
    EXPECT_EQ(sar_run("eval mission " + (m.dir / "none").string()).exit_code, 0);
  }
  {
    SCOPED_TRACE("an origin 10 km off the flight: the flat ground is still level where it flew");
    json flight = read(m.dir / "rec" / "uav1" / "flight.json");
    flight["origin"]["lat"] = flight["origin"]["lat"].get<double>() + 0.09;
    sar::test::write(m.dir / "rec" / "uav1" / "flight.json", flight);
    const CommandResult r =
        sar_run("detect " + (m.dir / "rec").string() + " --out " + (m.dir / "far").string() + " --quiet");
    ASSERT_EQ(r.exit_code, 0) << r.output;
    auto far = confirmed(m.dir / "far");  // on a plane at the origin the ground was 8 m off: none were
    ASSERT_EQ(live_bodies.size(), far.size());
    const sar::geo::LocalFrame live_frame(sar::test::kOrigin);
    for (auto& l : far) {  // into the live run's frame
      const Eigen::Vector3d ned = live_frame.to_ned({l.lat_deg, l.lon_deg, sar::test::kOrigin.alt_m});
      l.north_m = ned.x();
      l.east_m = ned.y();
    }
    EXPECT_LT(worst_difference_m(live_bodies, far), 0.05);
  }
  {
    SCOPED_TRACE("a first fix 11 km off (a GPS glitch): the flat ground stays under the flight");
    const fs::path csv = m.dir / "rec" / "uav1" / "frames.csv";
    std::vector<std::string> lines;
    {
      std::ifstream in(csv);
      for (std::string l; std::getline(in, l);) lines.push_back(l);
    }
    std::vector<std::string> cells;
    std::stringstream row(lines.at(1));
    for (std::string c; std::getline(row, c, ',');) cells.push_back(c);
    cells.at(3) = std::to_string(std::stod(cells.at(3)) + 0.1);  // lat_deg
    lines[1].clear();
    for (std::size_t i = 0; i < cells.size(); ++i) lines[1] += (i ? "," : "") + cells[i];
    {
      std::ofstream out(csv);
      for (const auto& l : lines) out << l << "\n";
    }
    const CommandResult r =
        sar_run("detect " + (m.dir / "rec").string() + " --out " + (m.dir / "glitch").string() + " --quiet");
    ASSERT_EQ(r.exit_code, 0) << r.output;
    auto got = confirmed(m.dir / "glitch");  // home under the first fix: the ground 9.8 m off, none found
    ASSERT_EQ(live_bodies.size(), got.size());
    const sar::geo::LocalFrame live_frame(sar::test::kOrigin);
    for (auto& l : got) {
      const Eigen::Vector3d ned = live_frame.to_ned({l.lat_deg, l.lon_deg, sar::test::kOrigin.alt_m});
      l.north_m = ned.x();
      l.east_m = ned.y();
    }
    EXPECT_LT(worst_difference_m(live_bodies, got), 0.05);
  }
  fs::remove_all(m.dir);
}

// The H20N still carries DJI's on-screen data (four lines of white text, top left): after the
// palette is undone the text is no candidate; what the thermal stage finds lies in the scene.
TEST(DetectRealFlight, H20nOnScreenDataIsNoCandidate) {
  SAR_REQUIRE_SHARED_DATA("dji-m300-h20n");
  const fs::path dir = sar::test::scratch_dir("detect-h20n");
  const fs::path still = sar::test::shared_data_dir() / "dji-m300-h20n/DJI_0006_R.JPG";
  fs::create_directories(dir / "stills");
  fs::copy_file(still, dir / "stills" / still.filename());
  const CommandResult r = sar_run("detect " + (dir / "stills").string() + " --palette ironbow --out " +
                                  (dir / "out").string() + " --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json rep = read(dir / "out" / "report.json");
  EXPECT_EQ(rep["frames_processed"], 1);
  // Where each observation is in the image: the still's own pose, as the detector had it.
  const sar::flight::DjiStill s = sar::flight::read_dji_still(still);
  const sar::geo::Camera cam = sar::flight::camera_from_exif(s).camera;
  const sar::db::Database map = sar::db::Database::open_existing(dir / "out" / "saliency-uav1.sqlite", {.read_only = true});
  sar::geo::VehiclePose v;
  v.position_ned_m = map.frame().to_ned({s.lat_deg, s.lon_deg, s.absolute_alt_m});
  v.attitude = s.flight;
  const sar::geo::CameraPose pose = sar::geo::camera_pose_from_gimbal(v, s.gimbal, {});
  int in_scene = 0;
  for (const auto& l : map.locations()) {
    const auto px = sar::geo::project_to_pixel(cam, pose, {l.north_m, l.east_m, -(s.absolute_alt_m - s.relative_alt_m - map.frame().origin().alt_m)});
    ASSERT_TRUE(px.has_value());
    EXPECT_FALSE(px->x() < 300 && px->y() < 100) << "a candidate at pixel " << px->transpose() << ", in the on-screen data";
    in_scene += cam.in_image(*px) ? 1 : 0;
  }
  EXPECT_GE(in_scene, 1);  // the two people and warm objects: the stage does find things
  fs::remove_all(dir);
}

TEST(DetectRealFlight, DjiH20tSurveyIsReadThermalOnlyAndReported) {
  SAR_REQUIRE_SHARED_DATA("dji-h20t");
  const fs::path out = sar::test::scratch_dir("detect-h20t") / "out";
  const CommandResult r =
      sar_run("detect " + (sar::test::shared_data_dir() / "dji-h20t").string() + " --out " + out.string() + " --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json rep = read(out / "report.json");
  EXPECT_EQ(rep["frames_processed"], 20);
  EXPECT_EQ(rep["frames_thermal_only"], 20);
  EXPECT_EQ(rep["bodies_thermal_only"], rep["bodies_confirmed"]);
  EXPECT_GT(rep["covered_km2"].get<double>(), 0.005);  // 20 stills at 95 m, about 1.5 s apart
  bool exif = false, palette = false;
  for (const auto& n : rep["notes"]) {
    exif |= n.get<std::string>().find("EXIF") != std::string::npos;
    palette |= n.get<std::string>().find("palette recovered") != std::string::npos;
  }
  EXPECT_TRUE(exif) << rep["notes"].dump(1);
  EXPECT_TRUE(palette) << rep["notes"].dump(1);
  EXPECT_TRUE(fs::exists(out / "map.png"));
  std::cout << "dji-h20t: " << rep["bodies_confirmed"] << " confirmed over " << rep["covered_km2"] << " km2 ("
            << rep["confirmed_per_km2"] << " per km2), " << rep["detector_ms_per_frame"] << " ms per frame\n";
  fs::remove_all(out.parent_path());
}

}  // namespace

namespace {

// A thermal video over moving ground with a warm, body-sized logo burned into every frame at the
// same place (a camera maker's mark): unmasked it is a candidate in every frame, the automatic
// mask (it stays while the scene moves) takes it out. The ground's own clutter makes candidates
// of its own, so each observation is put back into its frame to see whether it is the logo.
TEST(DetectVideo, ABurnedInLogoIsMaskedAndNeverACandidate) {
  const fs::path dir = sar::test::scratch_dir("detect-logo");
  const sar::geo::Camera cam(sar::geo::CameraIntrinsics::from_hfov(640, 512, sar::geo::deg_to_rad(40)));
  cam.save_yaml(dir / "ir.yaml");
  const cv::Point logo_px(540, 420);
  // Ground of a thermal camera's contrast (automatic gain spreads it over the grey levels).
  cv::Mat ground(1400, 2000, CV_8UC1);
  cv::randu(ground, cv::Scalar(20), cv::Scalar(200));
  cv::GaussianBlur(ground, ground, {0, 0}, 1.0);
  cv::VideoWriter video((dir / "ir.avi").string(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 10.0, {640, 512});
  ASSERT_TRUE(video.isOpened());
  for (int k = 0; k < 60; ++k) {
    cv::Mat f = ground(cv::Rect(20 * k, 8 * k, 640, 512)).clone();
    // 1.8 x 0.5 m at 40 m above the ground: 40 x 11 px.
    cv::ellipse(f, logo_px, {20, 6}, 30, 0, 360, cv::Scalar(235), cv::FILLED, cv::LINE_AA);
    cv::Mat bgr;
    cv::cvtColor(f, bgr, cv::COLOR_GRAY2BGR);
    video.write(bgr);
  }
  video.release();
  const double lat0_deg = 55.7, dlat_deg_per_s = 1e-5, alt_m = 140, ground_alt_m = 100;
  {
    std::ofstream csv(dir / "ir.csv");
    csv << std::setprecision(10) << "t_s,lat_deg,lon_deg,alt_m,gimbal_roll_deg,gimbal_pitch_deg,gimbal_yaw_deg\n";
    for (int k = 0; k <= 70; ++k) csv << 0.1 * k << "," << lat0_deg + dlat_deg_per_s * 0.1 * k << ",13.4," << alt_m << ",0,-90,0\n";
  }
  struct Run {
    json report;
    int observations = 0, at_logo = 0;
  };
  auto run = [&](const std::string& mask, const std::string& out) {
    Run got;
    const CommandResult r = sar_run("detect " + (dir / "ir.avi").string() + " --telemetry " + (dir / "ir.csv").string() +
                                    " --thermal-camera " + (dir / "ir.yaml").string() + " --ground-alt 100 --mask " +
                                    mask + " --out " + (dir / out).string() + " --quiet");
    EXPECT_EQ(r.exit_code, 0) << r.output;
    got.report = read(dir / out / "report.json");
    const fs::path file = dir / out / "saliency-uav1.sqlite";
    const sar::db::Database map = sar::db::Database::open_existing(file, {.read_only = true});
    sqlite3* db = nullptr;
    EXPECT_EQ(sqlite3_open_v2(file.c_str(), &db, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
    sqlite3_stmt* st = nullptr;
    EXPECT_EQ(sqlite3_prepare_v2(db, "SELECT t_s, north_m, east_m FROM observations", -1, &st, nullptr), SQLITE_OK);
    while (sqlite3_step(st) == SQLITE_ROW) {
      const double t_s = sqlite3_column_double(st, 0);
      sar::geo::VehiclePose v;
      v.position_ned_m = map.frame().to_ned({lat0_deg + dlat_deg_per_s * t_s, 13.4, alt_m});
      const sar::geo::CameraPose pose =
          sar::geo::camera_pose_from_gimbal(v, {.roll_rad = 0, .pitch_rad = -M_PI / 2, .yaw_rad = 0}, {});
      const Eigen::Vector3d at{sqlite3_column_double(st, 1), sqlite3_column_double(st, 2),
                               -(ground_alt_m - map.frame().origin().alt_m)};
      const auto px = sar::geo::project_to_pixel(cam, pose, at);
      ++got.observations;
      got.at_logo += px && (*px - Eigen::Vector2d(logo_px.x, logo_px.y)).norm() < 10 ? 1 : 0;  // its centroid
    }
    sqlite3_finalize(st);
    sqlite3_close(db);
    return got;
  };
  const Run bare = run("none", "bare"), masked = run("auto", "masked");
  EXPECT_EQ(bare.report["frames_processed"], 60);
  EXPECT_GE(bare.at_logo, 50) << bare.observations << " observations";  // the logo, in (nearly) every frame
  EXPECT_EQ(masked.at_logo, 0) << masked.report["notes"].dump(1);
  EXPECT_LT(masked.observations, bare.observations);
  bool found = false;
  for (const auto& n : masked.report["notes"]) found |= n.get<std::string>().find("burned-in pixels") != std::string::npos;
  EXPECT_TRUE(found) << masked.report["notes"].dump(1);
  std::cout << "logo: " << bare.at_logo << " of " << bare.observations << " observations unmasked, " << masked.at_logo
            << " of " << masked.observations << " masked\n";
  fs::remove_all(dir);
}

}  // namespace

namespace {

// A flight folder of `rows` (the first good) over one flat grey image, for sar detect.
fs::path little_flight(const std::string& name, const std::vector<std::string>& rows, const std::string& extra = "") {
  const fs::path dir = sar::test::scratch_dir(name);
  sar::geo::Camera(sar::geo::CameraIntrinsics::from_hfov(320, 256, sar::geo::deg_to_rad(40))).save_yaml(dir / "ir.yaml");
  cv::imwrite((dir / "a.png").string(), cv::Mat(256, 320, CV_8UC1, cv::Scalar(90)));
  std::ofstream(dir / "flight.json") << R"({"format": "sar-flight", "pointing": "ptu", "ground_alt_m": 100,
    "cameras": {"thermal": {"calibration": "ir.yaml"}})" << extra << "}";
  std::ofstream csv(dir / "frames.csv");
  csv << "t_s,thermal_file,lat_deg,lon_deg,alt_m,roll_deg,pitch_deg,yaw_deg,pan_deg,tilt_deg\n";
  for (const auto& r : rows) csv << r << "\n";
  return dir;
}

// The classes a careless or hostile user found: frames of another place, a recording with no
// usable frame, numbers that are not numbers on the command line, paths that cannot be walked,
// a camera under the elevation model.
TEST(DetectHostile, EachClassIsAClearErrorOrACountedDrop) {
  // Frames of two places (a still of another survey): the far one dropped, no giant map (the
  // reader drops it as off the flight's track, 9000 km in 0.5 s).
  const fs::path far = little_flight("hostile-far", {"0.0,a.png,47.8,8.0,140,0,0,0,0,-90",
                                                     "0.5,a.png,47.8,8.0,140,0,0,0,0,-90",
                                                     "1.0,a.png,22.5,114.0,140,0,0,0,0,-90"});
  CommandResult r = sar_run("detect " + far.string() + " --out " + (far / "out").string() + " --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json rep = read(far / "out" / "report.json");
  EXPECT_EQ(rep["vehicles"][0]["drop_reasons"].value("no frame: position jump", 0), 1) << rep.dump(1);
  EXPECT_EQ(rep["frames_processed"], 2);
  // The same recording given twice would be two vehicles adding up one view: refused.
  r = sar_run("detect " + far.string() + " " + (far / ".").string() + " --out " + (far / "twice").string() +
              " --quiet");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("given again"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(far / "twice"));
  // ... and so would a copy of it in another folder.
  const fs::path copy = far.parent_path() / "hostile-far-copy";
  fs::remove_all(copy);
  fs::create_directories(copy);
  for (const char* name : {"flight.json", "frames.csv", "a.png", "ir.yaml"})
    fs::copy_file(far / name, copy / name);
  r = sar_run("detect " + far.string() + " " + copy.string() + " --out " + (far / "copy").string() +
              " --quiet");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("one recording given twice (a copy)"), std::string::npos) << r.output;
  fs::remove_all(copy);
  // Ten thousand rows without a time in a row are frames dropped one by one, not a platform stuck:
  // the good rows after them are read.
  std::vector<std::string> rows = {"0.0,a.png,47.8,8.0,140,0,0,0,0,-90"};
  rows.insert(rows.end(), 10'001, "nan,a.png,47.8,8.0,140,0,0,0,0,-90");
  rows.insert(rows.end(), {"1.0,a.png,47.8,8.0,140,0,0,0,0,-90", "1.5,a.png,47.8,8.0,140,0,0,0,0,-90",
                           "1.7,a.png,95,8.0,140,0,0,0,0,-90"});
  const fs::path gap = little_flight("hostile-untimed", rows);
  r = sar_run("detect " + gap.string() + " --out " + (gap / "out").string() + " --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json untimed = read(gap / "out" / "report.json");
  EXPECT_EQ(untimed["frames_processed"], 3) << untimed.dump(1).substr(0, 2000);
  EXPECT_EQ(untimed["frames_dropped"], 10'002);
  // A dropped row never moves the flight's clock, back to 0 least of all (it said 0 s of flight).
  EXPECT_DOUBLE_EQ(untimed["sim_time_s"].get<double>(), 1.5);
  EXPECT_EQ(sar::test::read_text(gap / "out" / "mission.log").find("FAILED"), std::string::npos);
  fs::remove_all(gap);
  // Nothing usable: exit 2 with the reasons, the outputs kept for reading.
  const fs::path none = little_flight("hostile-none", {"0.0,missing.png,47.8,8.0,140,0,0,0,0,-90"});
  r = sar_run("detect " + none.string() + " --out " + (none / "out").string() + " --quiet");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("no frame of the recording could be used"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("missing image"), std::string::npos) << r.output;
  // Options: NaN, absurd values, a vehicle id with a path, refused naming the option.
  for (const std::string bad : {"--time-offset nan", "--time-offset 1e300", "--max-telemetry-gap nan",
                                 "--ground-alt inf", "--vehicle ../x"}) {
    r = sar_run("detect " + far.string() + " --out " + (far / "opt").string() + " --quiet " + bad);
    EXPECT_EQ(r.exit_code, 2) << bad << ": " << r.output;
    EXPECT_NE(r.output.find(bad.substr(0, bad.find(' '))), std::string::npos) << bad << ": " << r.output;
    EXPECT_FALSE(fs::exists(far / "opt")) << bad;
  }
  // Options for another kind of recording would be ignored without a word: refused, named.
  for (const std::string moot :
       {"--time-offset 2", "--telemetry x.csv", "--max-telemetry-gap 1", "--palette ironbow"}) {
    r = sar_run("detect " + far.string() + " --out " + (far / "moot").string() + " --quiet " + moot);
    EXPECT_EQ(r.exit_code, 2) << moot << ": " << r.output;
    EXPECT_NE(r.output.find(moot.substr(0, moot.find(' ')) + ": applies to"), std::string::npos)
        << moot << ": " << r.output;
    EXPECT_FALSE(fs::exists(far / "moot")) << moot;
  }
  // A --config that is no object of keys (null, [], a string) would set nothing, silently.
  for (const char* config : {"null", "[]", "\"hello\""}) {
    std::ofstream(far / "config.json") << config;
    r = sar_run("detect " + far.string() + " --config " + (far / "config.json").string() + " --out " +
                (far / "cfg").string() + " --quiet");
    EXPECT_EQ(r.exit_code, 2) << config << ": " << r.output;
    EXPECT_NE(r.output.find("config.json: expected an object of detection keys"), std::string::npos)
        << r.output;
  }
  // A frames.csv that is a link loop: bad input naming it, not a library's exception.
  const fs::path loop = little_flight("hostile-loop", {});
  fs::remove(loop / "frames.csv");
  fs::create_symlink(loop / "frames.csv", loop / "frames.csv");
  r = sar_run("detect " + loop.string() + " --out " + (loop / "out").string() + " --quiet");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("frames.csv"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(loop / "out"));
  // Under the elevation model (heights of another datum): every frame dropped, saying why.
  const fs::path low = little_flight("hostile-dem", {"0.0,a.png,55.7,13.4,110,0,0,0,0,-90"});
  std::vector<double> up(9, 5000.0);
  sar::geo::save_dem_geotiff(low / "high.tif", sar::geo::TerrainGrid({-100, -100}, 100.0, 3, 3, up),
                             sar::geo::LocalFrame({55.7, 13.4, 100}));
  r = sar_run("detect " + low.string() + " --dem " + (low / "high.tif").string() + " --out " + (low / "out").string() +
              " --quiet");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("below the ground"), std::string::npos) << r.output;
  // An elevation model with no data west of 5 m west of the camera (its holes), under half of a
  // 29 x 23 m view: what lies there was not searched.
  const fs::path half = little_flight(
      "hostile-half-dem", {"0.0,a.png,55.7,13.4,140,0,0,0,0,-90", "0.5,a.png,55.7,13.4,140,0,0,0,0,-90"});
  std::vector<double> holes(25, 0.0);
  for (int row = 0; row < 5; ++row)
    holes[static_cast<std::size_t>(row * 5)] = holes[static_cast<std::size_t>(row * 5 + 1)] = NAN;
  sar::geo::save_dem_geotiff(
      half / "half.tif",
      sar::geo::TerrainGrid({-20, -25}, 10.0, 5, 5, holes, sar::geo::TerrainGrid::Holes::allowed),
      sar::geo::LocalFrame({55.7, 13.4, 100}));
  r = sar_run("detect " + half.string() + " --dem " + (half / "half.tif").string() + " --out " +
              (half / "out").string() + " --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const double covered_km2 = read(half / "out" / "report.json")["covered_km2"].get<double>();
  EXPECT_GT(covered_km2, 0.0001);  // east of the holes: 0.00018 (the whole view 0.00068)
  EXPECT_LT(covered_km2, 0.0005);
  for (const auto& d : {far, none, loop, low, half}) fs::remove_all(d);
}

// Two flights of one recording whose truth files place one body 111 m apart: whichever was read
// first would silently win (a correct detection scored false, or a false one true).
TEST(DetectHostile, FlightsWhoseTruthsDisagreeAreRefused) {
  auto truth = [](double lat) {
    return json{{"type", "FeatureCollection"},
                {"features",
                 {{{"type", "Feature"},
                   {"properties", {{"id", "b1"}, {"kind", "person"}}},
                   {"geometry", {{"type", "Point"}, {"coordinates", {8.0, lat}}}}}}}};
  };
  const fs::path one = little_flight("truth-one", {"0.0,a.png,47.8,8.0,140,0,0,0,0,-90"},
                                     R"(, "vehicle_id": "uav1", "truth": "truth.geojson")");
  const fs::path two = little_flight("truth-two", {"0.0,a.png,47.8001,8.0,140,0,0,0,0,-90"},
                                     R"(, "vehicle_id": "uav2", "truth": "truth.geojson")");
  sar::test::write(one / "truth.geojson", truth(47.8));
  sar::test::write(two / "truth.geojson", truth(47.801));
  const CommandResult r = sar_run("detect " + one.string() + " " + two.string() + " --out " +
                                  (one / "out").string() + " --quiet");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("body 'b1' is 111"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("share one truth"), std::string::npos) << r.output;
  sar::test::write(two / "truth.geojson", truth(47.8));  // the same truth twice is one truth
  const CommandResult same = sar_run("detect " + one.string() + " " + two.string() + " --out " +
                                     (one / "same").string() + " --quiet");
  EXPECT_EQ(same.exit_code, 0) << same.output;
  EXPECT_EQ(read(one / "same" / "report.json")["bodies_truth"], 1);
  for (const auto& d : {one, two}) fs::remove_all(d);
}

// A ground height above the camera (or a metre under it: a wrong datum, a mistyped --ground-alt)
// would put every position somewhere: each such frame is dropped, saying why.
TEST(DetectHostile, ACameraAtOrUnderTheGroundLocatesNothing) {
  const fs::path dir = little_flight("hostile-under", {"0.0,a.png,55.7,13.4,99,0,0,0,0,-90",
                                                      "0.5,a.png,55.7,13.4,100.5,0,0,0,0,-90",
                                                      "1.0,a.png,55.7,13.4,140,0,0,0,0,-90"});
  const CommandResult r = sar_run("detect " + dir.string() + " --out " + (dir / "out").string() + " --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json rep = read(dir / "out" / "report.json");
  EXPECT_EQ(rep["frames_processed"], 1);
  EXPECT_EQ(rep["vehicles"][0]["drop_reasons"].value("invalid state", 0), 2) << rep.dump(1);
  EXPECT_NE(
      rep["vehicles"][0]["drop_examples"]["invalid state"].get<std::string>().find("1 m below the ground"),
      std::string::npos)
      << rep.dump(1);
  fs::remove_all(dir);
}

// A camera turned to the sky (the vehicle pitched up 80 deg, the PTU level) searched no ground:
// its frames are dropped with the reason, not counted processed with nothing found.
TEST(DetectHostile, ACameraLookingAtTheSkySearchesNothing) {
  const fs::path dir = little_flight(
      "hostile-sky", {"0.0,a.png,55.7,13.4,140,0,0,0,0,-90", "0.5,a.png,55.7,13.4,140,0,80,0,0,0",
                      "1.0,a.png,55.7,13.4,140,0,0,0,0,-90"});
  const CommandResult r = sar_run("detect " + dir.string() + " --out " + (dir / "out").string() + " --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json rep = read(dir / "out" / "report.json");
  EXPECT_EQ(rep["frames_processed"], 2) << rep.dump(1);
  EXPECT_EQ(rep["vehicles"][0]["drop_reasons"].value("no ground in view", 0), 1) << rep.dump(1);
  fs::remove_all(dir);
}

}  // namespace
