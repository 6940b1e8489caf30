// What a careless or hostile user found in the planning and map commands, one test per class:
// a polygon of thousands of vertices or with a repeated one, vehicle limits that would never end,
// a plan longer than the endurance; a map merged with itself or exported over itself, an empty or
// tampered map, a failed merge or import leaving a file behind; labelled thermal images whose
// annotation or image is not what it claims.
#include <sar/db/database.hpp>
#include <sar/geo/geodesy.hpp>

#include "run_sar.hpp"
#include "small_mission.hpp"
#include "test_data.hpp"

#include <gtest/gtest.h>
#include <sqlite3.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include <chrono>
#include <cmath>
#include <fstream>

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using sar::test::CommandResult;
using sar::test::sar_run;

const std::string kCamera = std::string(SAR_SOURCE_DIR) + "/data/cameras/pal-50deg.yaml";

json polygon(const std::vector<std::pair<double, double>>& ne) {
  return {{"type", "Polygon"}, {"coordinates", sar::test::ring(ne)}};
}

json vehicles(double speed = 10.0, double endurance = 1200.0) {
  json home = sar::test::lat_lon(-10, 0);
  home["alt_m"] = 60.0;
  return {{"vehicles", {{{"id", "uav1"}, {"home", home}, {"altitude_m", 40.0}, {"max_speed_mps", speed},
                         {"endurance_s", endurance}}}}};
}

struct Plan {
  fs::path dir = sar::test::scratch_dir("hostile-plan");
  CommandResult run(const json& area, const json& v, const std::string& camera = kCamera, const std::string& extra = "") {
    sar::test::write(dir / "area.geojson", area);
    sar::test::write(dir / "vehicles.json", v);
    fs::remove_all(dir / "out");
    return sar_run("plan scan --area " + (dir / "area.geojson").string() + " --vehicles " +
                   (dir / "vehicles.json").string() + " --camera " + camera + " --out " + (dir / "out").string() +
                   " --json " + extra);
  }
};

TEST(PlanScanHostile, ThousandsOfVerticesPlanQuicklyOrAreRefused) {
  Plan p;
  // A 100 x 80 m field traced at 4 cm steps along its edges: 10 000 vertices.
  std::vector<std::pair<double, double>> ring;
  for (int i = 0; i < 2500; ++i) ring.push_back({0.0, 0.04 * i});
  for (int i = 0; i < 2500; ++i) ring.push_back({0.032 * i, 100.0});
  for (int i = 0; i < 2500; ++i) ring.push_back({80.0, 100.0 - 0.04 * i});
  for (int i = 0; i < 2500; ++i) ring.push_back({80.0 - 0.032 * i, 0.0});
  const auto t0 = std::chrono::steady_clock::now();
  const CommandResult r = p.run(polygon(ring), vehicles());
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_EQ(r.exit_code, 0) << r.output.substr(0, 2000);
  EXPECT_LT(s, 20.0);
  EXPECT_GT(json::parse(r.output)["coverage"].get<double>(), 0.99) << r.output.substr(0, 2000);
  // A star of 3 000 spikes 10 m deep and 2 m apart has detail no simplification removes: refused,
  // naming the area. (Spikes centimetres apart are closed by the 0.5 m buffer and planned.)
  std::vector<std::pair<double, double>> star;
  for (int i = 0; i < 6000; ++i) {
    const double a = 2 * M_PI * i / 6000, radius = i % 2 ? 960.0 : 950.0;
    star.push_back({radius * std::cos(a), radius * std::sin(a)});
  }
  const auto t1 = std::chrono::steady_clock::now();
  const CommandResult refused = p.run(polygon(star), vehicles());
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count(), 20.0);
  EXPECT_EQ(refused.exit_code, 2) << refused.output.substr(0, 2000);
  EXPECT_NE(refused.output.find("vertices"), std::string::npos) << refused.output.substr(0, 2000);
}

TEST(PlanScanHostile, ARepeatedVertexIsOneVertex) {
  Plan p;
  const CommandResult plain = p.run(polygon({{0, 0}, {0, 60}, {40, 60}, {40, 0}}), vehicles());
  ASSERT_EQ(plain.exit_code, 0) << plain.output;
  const CommandResult repeated = p.run(polygon({{0, 0}, {0, 60}, {0, 60}, {40, 60}, {40, 0}, {40, 0}}), vehicles());
  ASSERT_EQ(repeated.exit_code, 0) << repeated.output;
  EXPECT_GT(json::parse(repeated.output)["coverage"].get<double>(), 0.99);
  EXPECT_NEAR(json::parse(repeated.output)["route_length_m"].get<double>(),
              json::parse(plain.output)["route_length_m"].get<double>(), 1.0);
}

TEST(PlanScanHostile, LimitsThatNeverEndAndPlansBeyondTheEnduranceAreRefused) {
  Plan p;
  const json area = polygon({{0, 0}, {0, 60}, {40, 60}, {40, 0}});
  for (const char* key : {"max_speed_mps", "max_accel_mps2", "max_yaw_rate_dps", "climb_rate_mps", "altitude_m"}) {
    json v = vehicles();
    v["vehicles"][0][key] = 1e-9;
    const CommandResult r = p.run(area, v);
    EXPECT_EQ(r.exit_code, 2) << key << ": " << r.output;
    EXPECT_NE(r.output.find(key), std::string::npos) << r.output;
  }
  const CommandResult short_lived = p.run(area, vehicles(10.0, 30.0));
  EXPECT_EQ(short_lived.exit_code, 2) << short_lived.output;
  EXPECT_NE(short_lived.output.find("endurance_s is 30 s"), std::string::npos) << short_lived.output;
}

// A map with one confirmed body, made by the API.
fs::path small_map(const fs::path& dir, const std::string& name) {
  const fs::path f = dir / name;
  auto db = sar::db::Database::open(f, sar::test::kOrigin, {.background_checkpoint = false});
  const auto flight = db.add_flight("uav1", "m", 0);
  const auto frame = db.add_frame(flight, 0, 1, 1, 1, 0);
  sar::db::Location l;
  l.north_m = 5;
  l.n_obs = 1;
  l.t_frame_s = 6;
  l.t_body_s = 4;
  l.status = sar::db::LocationStatus::confirmed;
  db.insert_observation(db.insert_location(l), frame, 1, 5, 0, true, 1);
  return f;
}

TEST(DbHostile, MapsAreNeitherCountedTwiceNorOverwrittenNorInvented) {
  const fs::path dir = sar::test::scratch_dir("hostile-db");
  const fs::path map = small_map(dir, "a.sqlite");
  fs::copy_file(map, dir / "copy.sqlite");
  // The same map twice, or a copy of it: refused, and no output left.
  for (const std::string& second : {map.string(), (dir / "copy.sqlite").string()}) {
    const CommandResult r = sar_run("db merge --out " + (dir / "m.sqlite").string() + " " + map.string() + " " + second);
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_NE(r.output.find("the same map"), std::string::npos) << r.output;
    EXPECT_FALSE(fs::exists(dir / "m.sqlite"));
    EXPECT_FALSE(fs::exists(dir / "m.sqlite.partial"));
  }
  // The merge rule's flags take the saliency rule's declared ranges.
  for (const char* flag : {"--radius 0.01", "--p-body-threshold 1.5", "--min-observation-s nan"}) {
    const CommandResult bad = sar_run("db merge --out " + (dir / "m.sqlite").string() + " " + map.string() + " " + flag);
    EXPECT_EQ(bad.exit_code, 2) << flag << ": " << bad.output;
    EXPECT_NE(bad.output.find(std::string(flag).substr(0, std::string(flag).find(' '))), std::string::npos) << bad.output;
    EXPECT_FALSE(fs::exists(dir / "m.sqlite"));
  }
  // Exporting over the map.
  CommandResult r = sar_run("db export " + map.string() + " --csv " + map.string());
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_EQ(sar::db::Database::open_existing(map, {.read_only = true}).locations().size(), 1u);
  // ... or over another map (a vehicle's onboard map given as the GeoJSON file by mistake).
  r = sar_run("db export " + map.string() + " --geojson " + (dir / "copy.sqlite").string());
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("copy.sqlite: an SQLite database"), std::string::npos) << r.output;
  EXPECT_EQ(sar::db::Database::open_existing(dir / "copy.sqlite", {.read_only = true}).locations().size(),
            1u);
  // An empty file is no map at (0, 0, 0).
  std::ofstream(dir / "empty.sqlite").close();
  r = sar_run("db export " + (dir / "empty.sqlite").string() + " --csv " + (dir / "e.csv").string());
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("empty file"), std::string::npos) << r.output;
  // A tampered map: its values are refused naming the file, not exported as they are.
  for (const char* sql : {"UPDATE locations SET status = 'maybe'", "UPDATE locations SET t_body_s = -3",
                                 "UPDATE locations SET lat_deg = 'north'"}) {
    const fs::path t = dir / "tampered.sqlite";
    fs::remove(t);
    fs::copy_file(map, t);
    sqlite3* h = nullptr;
    ASSERT_EQ(sqlite3_open(t.c_str(), &h), SQLITE_OK);
    ASSERT_EQ(sqlite3_exec(h, (std::string("PRAGMA ignore_check_constraints = 1; ") + sql).c_str(), nullptr, nullptr, nullptr), SQLITE_OK);
    sqlite3_close(h);
    r = sar_run("db export " + t.string() + " --csv " + (dir / "t.csv").string() + " --all");
    EXPECT_EQ(r.exit_code, 2) << sql << ": " << r.output;
    EXPECT_NE(r.output.find("tampered.sqlite"), std::string::npos) << sql << ": " << r.output;
    // Nor merged into another map: refused before anything is written.
    r = sar_run("db merge --out " + (dir / "tm.sqlite").string() + " " + map.string() + " " + t.string());
    EXPECT_EQ(r.exit_code, 2) << sql << ": " << r.output;
    EXPECT_NE(r.output.find("tampered.sqlite"), std::string::npos) << sql << ": " << r.output;
    EXPECT_FALSE(fs::exists(dir / "tm.sqlite"));
  }
  // A corrupted map names its file.
  {
    std::fstream f(dir / "copy.sqlite", std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(1500);
    for (int i = 0; i < 2000; ++i) f.put(static_cast<char>(i * 37));
  }
  r = sar_run("db export " + (dir / "copy.sqlite").string() + " --csv " + (dir / "c.csv").string() + " --all");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("copy.sqlite"), std::string::npos) << r.output;
  // A failed import into a new map leaves no map, so the retry is not refused.
  std::ofstream(dir / "bad.geojson") << "{\"type\": \"FeatureCollection\", \"features\": [{\"type\": \"Feature\"}]}";
  r = sar_run("db import-regions " + (dir / "new.sqlite").string() + " " + (dir / "bad.geojson").string() + " --origin 55.7,13.4,60");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_FALSE(fs::exists(dir / "new.sqlite"));
  fs::remove_all(dir);
}

}  // namespace

// A focal length of 10^9 px leaves a footprint of micrometres: the plan would need millions of
// lines. It is refused at once, naming the frame's ground size, not planned for minutes.
TEST(PlanScanHostile, AFootprintOfMicrometresIsRefusedQuickly) {
  Plan p;
  std::string yaml = sar::test::read_text(kCamera);
  const std::string f = "823.4906574756706";
  for (auto at = yaml.find(f); at != std::string::npos; at = yaml.find(f)) yaml.replace(at, f.size(), "1e9");
  std::ofstream(p.dir / "narrow.yaml") << yaml;
  const auto t0 = std::chrono::steady_clock::now();
  const CommandResult r = p.run(polygon({{0, 0}, {0, 30}, {30, 30}, {30, 0}}), vehicles(), (p.dir / "narrow.yaml").string());
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("m of ground across, too little for the detector's frame inset"), std::string::npos)
      << r.output;
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 10.0);
}

// A vehicle id names files: control characters, slashes and 300 characters are refused, naming
// the key, in vehicles.json as in a recording.
TEST(PlanScanHostile, AVehicleIdThatCannotNameAFileIsRefused) {
  Plan p;
  const json area = polygon({{0, 0}, {0, 30}, {30, 30}, {30, 0}});
  for (const std::string& id : {std::string("a\tb"), std::string("a/b"), std::string(300, 'a'), std::string("a\nb"),
                               std::string(".hidden")}) {
    json v = vehicles();
    v["vehicles"][0]["id"] = id;
    const CommandResult r = p.run(area, v);
    EXPECT_EQ(r.exit_code, 2) << id << ": " << r.output;
    EXPECT_NE(r.output.find("vehicles[0].id"), std::string::npos) << r.output;
    EXPECT_FALSE(fs::exists(p.dir / "out" / ("scan-" + id + ".plan")));
  }
  json v = vehicles();
  v["vehicles"][0]["id"] = std::string("a") + '\0' + "b";  // NUL: the file name would end at "a"
  const CommandResult r = p.run(area, v);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_FALSE(fs::exists(p.dir / "out" / "scan-a"));
}

TEST(PlanScanHostile, AbsurdFlagValuesAreRefusedNamingTheFlag) {
  Plan p;
  const json area = polygon({{0, 0}, {0, 30}, {30, 30}, {30, 0}});
  sar::test::write(p.dir / "nofly.geojson", polygon({{10, 10}, {10, 16}, {16, 16}, {16, 10}}));
  const CommandResult r = p.run(area, vehicles(), kCamera, "--nofly " + (p.dir / "nofly.geojson").string() + " --clearance-m 1e300");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("--clearance-m"), std::string::npos) << r.output;
  // An angle of 10^300 degrees is finite, but its sine means nothing.
  const CommandResult yaw = sar_run("geo locate --camera " + kCamera +
                                    " --lat 55 --lon 13 --alt 100 --roll 0 --pitch 0 --yaw 1e300 --pan 0 --tilt -90 --pixel 0,0");
  EXPECT_EQ(yaw.exit_code, 2) << yaw.output;
  EXPECT_NE(yaw.output.find("yaw"), std::string::npos) << yaw.output;
  EXPECT_NE(yaw.output.find("[-360, 360]"), std::string::npos) << yaw.output;
}

// Local metres are a tangent plane at the map's origin: regions or maps thousands of km away
// would be stored distorted (a 30 m square at the other hemisphere's latitude came out 345 m2).
TEST(DbHostile, RegionsAndMapsFarFromTheOriginAreRefused) {
  const fs::path dir = sar::test::scratch_dir("hostile-far");
  const json far = {{"type", "FeatureCollection"},
                    {"features", {{{"type", "Feature"}, {"properties", {{"kind", "water"}}},
                                   {"geometry", polygon({{0, 0}, {0, 30}, {30, 30}, {30, 0}})}}}}};
  sar::test::write(dir / "regions.geojson", far);
  const CommandResult r = sar_run("db import-regions " + (dir / "far.sqlite").string() + " " +
                                  (dir / "regions.geojson").string() + " --origin -33,151,10");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("km from the origin"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "far.sqlite"));
  // Two maps of searches 15 000 km apart are not one search.
  const fs::path here = small_map(dir, "here.sqlite");
  {
    auto db = sar::db::Database::open(dir / "there.sqlite", sar::geo::Geodetic{-33.0, 151.0, 10.0}, {.background_checkpoint = false});
  }
  const CommandResult m = sar_run("db merge --out " + (dir / "m.sqlite").string() + " " + here.string() + " " +
                                  (dir / "there.sqlite").string());
  EXPECT_EQ(m.exit_code, 2) << m.output;
  EXPECT_NE(m.output.find("km from"), std::string::npos) << m.output;
  EXPECT_FALSE(fs::exists(dir / "m.sqlite"));
}

namespace {

// `sar eval thermal` on one labelled frame: the annotation given, the image as written.
struct LabelledFrame {
  fs::path dir = sar::test::scratch_dir("hostile-voc");
  std::string stem = "0_60_90_0_00001";
  CommandResult run(const std::string& annotation, const std::string& image_ext = ".png") {
    fs::create_directories(dir / "ann");
    std::ofstream(dir / "ann" / (stem + ".xml"), std::ios::binary) << annotation;
    return sar_run("eval thermal --json --images " + (dir / image_ext.substr(1)).string() +
                   " --annotations " + (dir / "ann").string());
  }
  void write_image(const cv::Mat& image, const std::string& ext = ".png") {
    fs::create_directories(dir / ext.substr(1));
    ASSERT_TRUE(cv::imwrite((dir / ext.substr(1) / (stem + ext)).string(), image));
  }
};

std::string voc(const std::string& objects,
                const std::string& size = "<size><width>640</width><height>512</height></size>") {
  return "<annotation><filename>0_60_90_0_00001.png</filename>" + size + objects + "</annotation>";
}

std::string object(const std::string& name, const std::string& xmin, const std::string& ymin,
                   const std::string& xmax, const std::string& ymax, const std::string& extra = "") {
  return "<object><name>" + name + "</name>" + extra + "<bndbox><xmin>" + xmin + "</xmin><ymin>" + ymin +
         "</ymin><xmax>" + xmax + "</xmax><ymax>" + ymax + "</ymax></bndbox></object>";
}

}  // namespace

// The annotation is the truth every figure is measured against: one that is not well-formed
// Pascal VOC, or whose boxes are not boxes in the image, was read as fewer or more persons and
// reported as recall (a long <object> crashed the regex reader). Each is refused naming the file.
TEST(EvalThermalHostile, AnnotationsThatAreNotVocBoxesInTheImageAreRefusedNamingTheFile) {
  LabelledFrame f;
  f.write_image(cv::Mat(512, 640, CV_8UC1, cv::Scalar(90)));
  const std::string person = object("Person", "300", "200", "320", "230");
  const CommandResult good = f.run(voc(person));
  ASSERT_EQ(good.exit_code, 0) << good.output;
  EXPECT_EQ(json::parse(good.output)["persons"], 1) << good.output;
  EXPECT_EQ(json::parse(good.output)["annotations_without_image"], 0) << good.output;
  // An annotation whose image is missing holds persons nobody looked for: it is counted, and said.
  std::ofstream(f.dir / "ann" / "0_60_90_0_00002.xml") << voc(person);
  const CommandResult orphan = f.run(voc(person));
  ASSERT_EQ(orphan.exit_code, 0) << orphan.output;
  EXPECT_EQ(json::parse(orphan.output)["persons"], 1) << orphan.output;
  EXPECT_EQ(json::parse(orphan.output)["annotations_without_image"], 1) << orphan.output;
  fs::remove(f.dir / "ann" / "0_60_90_0_00002.xml");
  // A long but well-formed object is an object.
  const CommandResult long_pose = f.run(
      voc(object("Person", "300", "200", "320", "230", "<pose>" + std::string(200000, 'x') + "</pose>")));
  ASSERT_EQ(long_pose.exit_code, 0) << long_pose.output;
  EXPECT_EQ(json::parse(long_pose.output)["persons"], 1) << long_pose.output;
  const std::string whole = voc(person);
  const std::vector<std::pair<std::string, std::string>> refused = {
      {"\x13\x88garbage\xff", "not well-formed XML"},
      {"", "not well-formed XML"},
      {whole.substr(0, whole.size() / 2), "not well-formed XML"},
      {whole + whole, "not a Pascal VOC annotation"},
      {"<annotation><object></bndbox></object></annotation>", "not well-formed XML"},
      {"<kml>" + person + "</kml>", "not a Pascal VOC annotation"},
      {"<!DOCTYPE a [<!ENTITY p \"Person\">]>" + voc(object("&p;", "300", "200", "320", "230")), "DOCTYPE"},
      {voc(object("Person", "300", "200", "228", "230")), "inverted or outside"},
      {voc(object("Person", "-5", "200", "20", "230")), "inverted or outside"},
      {voc(object("Person", "300", "200", "300", "230")), "inverted or outside"},
      {voc(object("Person", "600", "200", "700", "230")), "inverted or outside"},
      {voc(object("Person", "300", "200", "1e20", "230")), "inverted or outside"},
      {voc(object("Person", ".", "200", "320", "230")), "<xmin> is '.', not a number"},
      {voc(object("Person", "300", "200", std::string(400, '9'), "230")), "not a number"},
      {voc(object("Person", "300", "200", "nan", "230")), "not a number"},
      {voc("<object><name>Person</name></object>"), "no <bndbox>"},
      {voc(object("Pers\xff\xfeon", "300", "200", "320", "230")), "not UTF-8"},
      {voc(person, "<size><width>1280</width><height>1024</height></size>"), "drawn on a 1280 x 1024 image"},
      {[&] {
         std::string crowd;
         for (int k = 0; k < 2001; ++k) crowd += person;
         return voc(crowd);
       }(),
       "more than 2000 objects"},
  };
  for (const auto& [text, why] : refused) {
    const CommandResult r = f.run(text);
    EXPECT_EQ(r.exit_code, 2) << why << ": " << r.output;
    EXPECT_NE(r.output.find(f.stem + ".xml"), std::string::npos) << why << ": " << r.output;
    EXPECT_NE(r.output.find(why), std::string::npos) << r.output;
  }
  fs::remove_all(f.dir);
}

// A 16-bit frame was cut to 8 bits and a JPEG cut short decoded half grey, each scored as a
// frame; a 1 x 1 image failed in OpenCV without naming it. Each is refused naming the image.
TEST(EvalThermalHostile, ImagesThatAreNotEightBitFramesAreRefusedNamingTheImage) {
  LabelledFrame f;
  const std::string annotation = voc(object("Person", "300", "200", "320", "230"));
  f.write_image(cv::Mat(512, 640, CV_16UC1, cv::Scalar(30000)));
  CommandResult r = f.run(annotation);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find(f.stem + ".png: not an 8-bit image (16 bits"), std::string::npos) << r.output;
  f.write_image(cv::Mat(1, 1, CV_8UC1, cv::Scalar(30)));
  r = f.run(voc("", ""));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find(f.stem + ".png: 1 x 1 pixels"), std::string::npos) << r.output;
  // A JPEG cut short.
  cv::Mat noise(512, 640, CV_8UC1);
  cv::randu(noise, 0, 255);
  f.write_image(noise, ".jpg");
  const fs::path jpg = f.dir / "jpg" / (f.stem + ".jpg");
  r = f.run(annotation, ".jpg");
  ASSERT_EQ(r.exit_code, 0) << r.output;  // whole, it is a frame
  fs::resize_file(jpg, fs::file_size(jpg) / 2);
  r = f.run(annotation, ".jpg");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find(f.stem + ".jpg: a JPEG that does not end with its end-of-image marker"),
            std::string::npos)
      << r.output;
  fs::remove_all(f.dir);
}
