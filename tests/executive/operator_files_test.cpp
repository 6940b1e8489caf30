// Areas drawn in Google Earth (KML) and QGroundControl (.plan) plan and fly like GeoJSON ones.
#include <sar/geo/geodesy.hpp>
#include <sar/geo/geojson.hpp>
#include <sar/geo/polygon_file.hpp>
#include <sar/sim/pedestrians.hpp>

#include "cot_sender.hpp"
#include "run_sar.hpp"
#include "small_mission.hpp"
#include "test_data.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <pugixml.hpp>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <map>
#include <set>
#include <thread>

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using sar::test::CommandResult;
using sar::test::sar_run;

const fs::path kMissions = fs::path(SAR_SOURCE_DIR) / "data/missions";

// Datagrams to 127.0.0.1 on a port of the system's choosing, collected until stopped.
class UdpListener {
 public:
  UdpListener() {
    fd_ = ::socket(AF_INET, SOCK_DGRAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = 0;
    EXPECT_EQ(::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
    socklen_t n = sizeof a;
    ::getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &n);
    port_ = ntohs(a.sin_port);
    timeval timeout{0, 200'000};
    ::setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof timeout);
    thread_ = std::thread([this] {
      char buffer[65536];
      while (!stop_) {
        const ssize_t got = ::recv(fd_, buffer, sizeof buffer, 0);
        if (got > 0) datagrams_.emplace_back(buffer, static_cast<std::size_t>(got));
      }
    });
  }
  ~UdpListener() {
    stop();
    ::close(fd_);
  }
  std::vector<std::string> stop() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
    return datagrams_;
  }
  int port() const { return port_; }

 private:
  int fd_ = -1, port_ = 0;
  std::atomic<bool> stop_{false};
  std::thread thread_;
  std::vector<std::string> datagrams_;
};

// ogrinfo's feature count per layer of a file (GDAL reads what GIS tools read).
std::map<std::string, int> ogr_layers(const fs::path& file) {
  std::map<std::string, int> layers;
  const std::string command = "ogrinfo -ro -al -so '" + file.string() + "' 2>&1";
  FILE* pipe = ::popen(command.c_str(), "r");
  if (!pipe) return layers;
  char line[4096];
  std::string layer;
  while (std::fgets(line, sizeof line, pipe)) {
    const std::string l(line);
    if (l.rfind("Layer name: ", 0) == 0) layer = l.substr(12, l.find_last_not_of("\r\n") - 11);
    if (l.rfind("Feature Count: ", 0) == 0) layers[layer] = std::stoi(l.substr(15));
  }
  EXPECT_EQ(::pclose(pipe), 0) << command;
  return layers;
}

// The paper mission's scan, planned from its area as GeoJSON, as Google Earth's KML and as
// QGroundControl's survey: the same polygon gives the same routes.
TEST(OperatorFiles, ThePaperAreaFromKmlAndPlanPlansTheGeoJsonsScan) {
  const fs::path dir = sar::test::scratch_dir("operator-paper-plan");
  json mission = json::parse(std::ifstream(kMissions / "paper.json"));
  json vehicles = json::array();
  for (json v : mission["vehicles"]) {
    for (const char* k : {"thermal_camera", "colour_camera", "colour_offset_m", "ptu", "frame_rate_hz"}) v.erase(k);
    vehicles.push_back(v);
  }
  std::ofstream(dir / "vehicles.json") << json{{"vehicles", vehicles}}.dump();
  json metrics;
  for (const char* area : {"paper-area.geojson", "paper-area.kml", "paper-area.plan"}) {
    const CommandResult r = sar_run("plan scan --area " + (kMissions / area).string() + " --vehicles " +
                                    (dir / "vehicles.json").string() + " --camera " +
                                    (fs::path(SAR_SOURCE_DIR) / "data/cameras/pal-50deg.yaml").string() + " --out " +
                                    (dir / area).string() + " --json");
    ASSERT_EQ(r.exit_code, 0) << area << ": " << r.output;
    const json m = json::parse(r.output);
    if (metrics.is_null()) {
      metrics = m;
      continue;
    }
    EXPECT_NEAR(m["coverage"].get<double>(), metrics["coverage"].get<double>(), 1e-6) << area;
    ASSERT_EQ(m["vehicles"].size(), metrics["vehicles"].size()) << area;
    for (std::size_t v = 0; v < m["vehicles"].size(); ++v)
      EXPECT_NEAR(m["vehicles"][v]["route_length_m"].get<double>(), metrics["vehicles"][v]["route_length_m"].get<double>(), 0.05)
          << area << " vehicle " << v;
  }
}

// A mission whose area is a QGroundControl plan with a geofence exclusion, and whose excluded
// region was drawn in Google Earth: it flies, finds the bodies, sends each to a TAK port as it is
// confirmed, and writes files GIS tools open, the area back as KML among them.
TEST(OperatorFiles, AMissionFromAPlanAndAKmlFliesAndWritesTheAreaAsKml) {
  if (!sar::sim::vtest_avi()) GTEST_SKIP() << "vtest.avi not found (Debian opencv-doc)";
  sar::test::SmallMission m("operator-small");
  const sar::geo::LocalFrame frame(sar::test::kOrigin);
  auto latlon = [&](double n, double e) {
    const sar::geo::Geodetic g = frame.to_geodetic({n, e, 0});
    return json::array({g.lat_deg, g.lon_deg});
  };
  json plan = json::parse(std::ifstream(kMissions / "paper-area.plan"));
  plan["mission"]["items"][1]["polygon"] = {latlon(0, 0), latlon(30, 0), latlon(30, 36), latlon(0, 36)};
  plan["geoFence"]["polygons"] = {{{"inclusion", false}, {"version", 1},
                                   {"polygon", {latlon(-3, 40), latlon(-3, 44), latlon(-1, 44), latlon(-1, 40)}}}};
  std::ofstream(m.dir / "area.plan") << plan.dump(4);
  const sar::geo::Polygon shed = sar::geo::make_polygon({{27, 2}, {27, 5}, {29, 5}, {29, 2}, {27, 2}});
  std::ofstream(m.dir / "shed.kml") << sar::geo::kml_of({{"Shed", "building", {shed}}}, frame, "drawn");
  m.doc["search_area"] = "area.plan";
  m.doc["excluded_regions"] = {"shed.kml"};
  UdpListener tak;
  const CommandResult r = m.run("out", "--cot udp://127.0.0.1:" + std::to_string(tak.port()));
  const std::vector<std::string> events = tak.stop();
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json rep = m.report();
  EXPECT_EQ(rep["true_positives"], 2) << rep.dump(1);

  // Each confirmed body reached the TAK port as it was confirmed, near where the merged map puts
  // it (later frames still refine it), with the 95 % ellipse of the vehicle's map.
  const json bodies = json::parse(std::ifstream(m.dir / "out/bodies.geojson"));
  std::vector<sar::geo::Geodetic> found;
  for (const auto& f : bodies["features"])
    if (f["geometry"]["type"] == "Point")
      found.push_back({f["geometry"]["coordinates"][1].get<double>(), f["geometry"]["coordinates"][0].get<double>(), 0.0});
  ASSERT_EQ(found.size(), 2u);
  ASSERT_EQ(events.size(), found.size());
  std::vector<int> matched(found.size(), 0);
  for (const auto& text : events) {
    pugi::xml_document cot;
    ASSERT_TRUE(cot.load_string(text.c_str())) << text;
    const pugi::xml_node event = cot.child("event");
    EXPECT_EQ(std::string(event.attribute("type").value()), "b-r-f-h-c");
    const std::string uid = event.attribute("uid").value();
    EXPECT_EQ(uid.rfind("sar-operator-small-uav1-body-", 0), 0u) << uid;
    const pugi::xml_node point = event.child("point");
    const sar::geo::Geodetic sent{point.attribute("lat").as_double(), point.attribute("lon").as_double(), 0.0};
    std::size_t nearest = 0;
    for (std::size_t i = 1; i < found.size(); ++i)
      if (sar::geo::geodesic_inverse(sent, found[i]).distance_m < sar::geo::geodesic_inverse(sent, found[nearest]).distance_m)
        nearest = i;
    EXPECT_LT(sar::geo::geodesic_inverse(sent, found[nearest]).distance_m, 1.0) << uid;
    ++matched[nearest];
    EXPECT_GT(point.attribute("ce").as_double(), 0.0) << uid;
    EXPECT_LT(point.attribute("ce").as_double(), 10.0) << uid;  // the 95 % ellipse, not "unknown"
    EXPECT_LT(std::string(event.attribute("start").value()), std::string(event.attribute("stale").value()));
  }
  EXPECT_EQ(matched, std::vector<int>(found.size(), 1));  // each body once

  // GIS tools read every vector output; GPX has a waypoint per body and the routes as tracks.
  const auto gpx = ogr_layers(m.dir / "out/bodies.gpx");
  EXPECT_EQ(gpx.at("waypoints"), 2);
  std::set<int> trips;
  const json delivery = json::parse(std::ifstream(m.dir / "out/delivery-routes.geojson"));
  for (const auto& f : delivery["features"])
    if (f["geometry"]["type"] == "LineString") trips.insert(f["properties"]["trip"].get<int>());
  EXPECT_GE(trips.size(), 1u);
  EXPECT_EQ(gpx.at("tracks"), 1 + static_cast<int>(trips.size()));  // uav1's scan route and each delivery trip
  pugi::xml_document gpx_doc;
  ASSERT_TRUE(gpx_doc.load_file((m.dir / "out/bodies.gpx").c_str()));
  const pugi::xml_node wpt = gpx_doc.child("gpx").child("wpt");
  EXPECT_EQ(std::string(gpx_doc.child("gpx").attribute("version").value()), "1.1");
  EXPECT_EQ(std::string(wpt.child("name").child_value()).rfind("body ", 0), 0u);
  EXPECT_NE(std::string(wpt.child("desc").child_value()).find("95 % radius"), std::string::npos);
  int geojson_features = 0;
  for (const auto& [layer, n] : ogr_layers(m.dir / "out/bodies.geojson")) geojson_features += n;
  EXPECT_EQ(geojson_features, 4);  // two points, two ellipses
  int kml_features = 0;
  for (const auto& [layer, n] : ogr_layers(m.dir / "out/bodies.kml")) kml_features += n;
  EXPECT_EQ(kml_features, 2);
  int area_features = 0;
  for (const auto& [layer, n] : ogr_layers(m.dir / "out/search-area.kml")) area_features += n;
  EXPECT_EQ(area_features, 3);
  for (const char* file : {"excluded.geojson", "search-area.geojson", "track.geojson", "scan-routes.kml"}) {
    int n = 0;
    for (const auto& [layer, count] : ogr_layers(m.dir / "out" / file)) n += count;
    EXPECT_GT(n, 0) << file;
  }
  const json excluded = json::parse(std::ifstream(m.dir / "out/excluded.geojson"));
  ASSERT_EQ(excluded["features"].size(), 2u);  // the plan's exclusion fence, then the shed
  EXPECT_EQ(excluded["features"][0]["properties"]["kind"], "no_fly");
  EXPECT_EQ(excluded["features"][1]["properties"]["kind"], "building");
  const auto back = sar::geo::parse_polygon_features(sar::geo::read_text_file(m.dir / "out/search-area.kml"),
                                                     "search-area.kml", frame);
  ASSERT_EQ(back.size(), 3u);
  EXPECT_NEAR(sar::geo::area_m2(back[0].shape), 30.0 * 36.0, 0.5);
  EXPECT_NEAR(sar::geo::area_m2(back[2].shape), 6.0, 0.05);
  EXPECT_EQ(sar::geo::kind_of(back[2]), "building");
}

}  // namespace

namespace {

TEST(OperatorFiles, ABadCotAddressIsRefusedNamingItAndWritesNothing) {
  sar::test::SmallMission m("operator-bad-cot");
  for (const std::string url :
       {"http://127.0.0.1:4242", "udp://127.0.0.1:99999", "udp://127.0.0.1", "udp://:4242", "udp://::1:4242", "udp://[::1:4242"}) {
    const CommandResult r = m.run("out", "--cot " + url);
    EXPECT_EQ(r.exit_code, 2) << url;
    EXPECT_NE(r.output.find("--cot " + url + ": "), std::string::npos) << r.output;
    EXPECT_FALSE(fs::exists(m.dir / "out") && !fs::is_empty(m.dir / "out")) << url;
  }
}

}  // namespace

namespace {

// Two vehicles confirming one body (their onboard ids differ) update one TAK marker; a body
// farther than the revisit radius is a marker of its own.
TEST(OperatorFiles, ConfirmationsOfOneBodyUpdateOneTakMarker) {
  UdpListener tak;
  sar::executive::CotSender cot("udp://127.0.0.1:" + std::to_string(tak.port()), "--cot", 1.8e9, 6.0);
  auto body = [](long id, double n, double e) {
    sar::db::Location l;
    l.id = id;
    l.north_m = n;
    l.east_m = e;
    l.lat_deg = 55.7 + n * 1e-5;
    l.lon_deg = 13.4 + e * 1e-5;
    l.status = sar::db::LocationStatus::confirmed;
    return l;
  };
  EXPECT_EQ(cot.send(body(1, 0, 0), "m-uav1", 10), "");
  EXPECT_EQ(cot.send(body(7, 3, 4), "m-uav2", 20), "");  // 5 m away: the same body
  EXPECT_EQ(cot.send(body(2, 30, 0), "m-uav1", 30), "");
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // loopback delivers at once; the reader drains it
  const std::vector<std::string> events = tak.stop();
  ASSERT_EQ(events.size(), 3u);
  std::vector<std::string> uids;
  for (const auto& e : events) {
    pugi::xml_document d;
    ASSERT_TRUE(d.load_string(e.c_str()));
    uids.push_back(d.child("event").attribute("uid").value());
  }
  EXPECT_EQ(uids, (std::vector<std::string>{"m-uav1-body-1", "m-uav1-body-1", "m-uav1-body-2"}));
  EXPECT_EQ(cot.sent(), 3);
}

}  // namespace
