// Plan files (QGroundControl), route GeoJSON/KML and vehicles.json.
#include <gtest/gtest.h>

#include <sar/geo/error.hpp>
#include <sar/geo/numbers.hpp>
#include <sar/planning/plan_files.hpp>
#include <sar/tools/plan_scenarios.hpp>

#include "test_data.hpp"

namespace bg = boost::geometry;
using namespace sar;

namespace {

std::vector<nlohmann::json> items_with(const nlohmann::json& plan, int command) {
  std::vector<nlohmann::json> out;
  for (const auto& item : plan["mission"]["items"])
    if (item["command"] == command) out.push_back(item);
  return out;
}

}  // namespace

TEST(PlanFiles, ScanPlansAreQGroundControlMissions) {
  const auto problem = tools::complex_scan_problem();
  const auto plan = planning::plan_scan(problem);
  const auto dir = sar::test::scratch_dir("plan_files_scan");
  planning::write_scan_files(dir, plan, problem);
  geo::MultiPolygon allowed;  // the area grown by the footprint's reach, or on a transit
  bg::buffer(problem.area, allowed, bg::strategy::buffer::distance_symmetric<double>(30.0),
             bg::strategy::buffer::side_straight(), bg::strategy::buffer::join_round(),
             bg::strategy::buffer::end_round(), bg::strategy::buffer::point_circle());
  for (std::size_t v = 0; v < plan.vehicles.size(); ++v) {
    const auto& scan = plan.vehicles[v];
    const nlohmann::json file =
        nlohmann::json::parse(sar::test::read_text(dir / ("scan-" + scan.vehicle_id + ".plan")));
    EXPECT_EQ(file["fileType"], "Plan");
    EXPECT_EQ(file["groundStation"], "QGroundControl");
    EXPECT_EQ(file["mission"]["version"], 2);
    const auto& items = file["mission"]["items"];
    ASSERT_GE(items.size(), 5u);
    EXPECT_EQ(items.front()["command"], planning::mav_cmd::kTakeoff);
    EXPECT_EQ(items.back()["command"], planning::mav_cmd::kLand);
    EXPECT_EQ(items_with(file, planning::mav_cmd::kVideoStart).size(), 1u);
    EXPECT_EQ(items_with(file, planning::mav_cmd::kVideoStop).size(), 1u);
    EXPECT_EQ(file["geoFence"]["polygons"].size(), problem.no_fly.size());
    for (const auto& fence : file["geoFence"]["polygons"]) EXPECT_FALSE(fence["inclusion"].get<bool>());
    // Every waypoint is a route point: inside the (grown) area while scanning, on a transit else.
    bool scanning = false;
    int waypoints = 0;
    for (const auto& item : items) {
      if (item["command"] == planning::mav_cmd::kVideoStart) scanning = true;
      if (item["command"] == planning::mav_cmd::kVideoStop) scanning = false;
      if (item["command"] != planning::mav_cmd::kWaypoint) continue;
      ++waypoints;
      const auto& p = item["params"];
      EXPECT_EQ(item["frame"], 3);
      EXPECT_DOUBLE_EQ(p[6].get<double>(), problem.vehicles[v].altitude_m);
      const Eigen::Vector3d ned =
          problem.frame.to_ned({p[4].get<double>(), p[5].get<double>(), problem.frame.origin().alt_m});
      const geo::PointEN at{ned.y(), ned.x()};
      double nearest = 1e300;
      for (const auto& q : scan.route.points) nearest = std::min(nearest, bg::distance(at, q));
      EXPECT_LT(nearest, 0.05);
      if (scanning) {
        EXPECT_TRUE(bg::covered_by(at, allowed)) << bg::wkt(at);
      }
    }
    EXPECT_EQ(waypoints + 1, static_cast<int>(scan.route.points.size()));  // all but the home
  }
  const nlohmann::json routes = nlohmann::json::parse(sar::test::read_text(dir / "scan-routes.geojson"));
  EXPECT_EQ(routes["type"], "FeatureCollection");
  for (const auto& f : routes["features"]) EXPECT_EQ(f["geometry"]["type"], "LineString");
  EXPECT_NE(sar::test::read_text(dir / "scan-routes.kml").find("<LineString>"), std::string::npos);
}

TEST(PlanFiles, DeliveryPlansDropAtEveryBody) {
  const auto problem = tools::delivery_problem();
  const auto plan = planning::plan_delivery(problem);
  for (std::size_t v = 0; v < plan.vehicles.size(); ++v) {
    const nlohmann::json file = planning::delivery_plan_file(plan, v, problem);
    std::size_t bodies = 0;
    for (const auto& t : plan.vehicles[v].trips) bodies += t.bodies.size();
    const int drop =
        problem.vehicles[v].payload == "winch" ? planning::mav_cmd::kWinch : planning::mav_cmd::kGripper;
    EXPECT_EQ(items_with(file, drop).size(), bodies);
    EXPECT_EQ(items_with(file, planning::mav_cmd::kTakeoff).size(), plan.vehicles[v].trips.size());
    EXPECT_EQ(items_with(file, planning::mav_cmd::kLand).size(), plan.vehicles[v].trips.size());
    EXPECT_EQ(file["geoFence"]["polygons"].size(), 20u);
  }
  const nlohmann::json routes = planning::delivery_routes_geojson(plan, problem);
  int served = 0;
  for (const auto& f : routes["features"])
    if (f["geometry"]["type"] == "Point") served += f["properties"]["status"] == "served";
  EXPECT_EQ(served, 11);
}

// docs/planning.md's vehicle table is the declaration's: every key with its default and range.
TEST(VehiclesFile, EveryKeyIsDocumentedWithItsRange) {
  const std::string doc = sar::test::read_text(std::filesystem::path(SAR_SOURCE_DIR) / "docs/planning.md");
  ASSERT_FALSE(doc.empty());
  const planning::VehicleSpec defaults;
  for (const auto& p : planning::vehicle_parameters()) {
    const std::string row = "| `" + std::string(p.key) + "` | ";
    const auto at = doc.find(row);
    ASSERT_NE(at, std::string::npos) << p.key;
    const std::string line = doc.substr(at, doc.find('\n', at) - at);
    EXPECT_NE(line.find("| " + geo::format_number(p.get(defaults)) + " |"), std::string::npos) << line;
    EXPECT_NE(line.find(geo::format_number(p.min_value) + ", " + geo::format_number(p.max_value) + "]"), std::string::npos)
        << line;
  }
}

TEST(VehiclesFile, ParsesAndNamesBadKeys) {
  const nlohmann::json good = tools::vehicles_json(tools::paper_scan_problem().vehicles);
  const auto vehicles = planning::parse_vehicles(good, "v.json");
  ASSERT_EQ(vehicles.size(), 2u);
  EXPECT_EQ(vehicles[1].id, "uav2");
  EXPECT_DOUBLE_EQ(vehicles[0].altitude_m, 50.0);

  auto expect_error = [](nlohmann::json doc, const std::string& needle) {
    try {
      (void)planning::parse_vehicles(doc, "v.json");
      ADD_FAILURE() << "expected an error naming " << needle;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  nlohmann::json unknown = good;
  unknown["vehicles"][1]["speed"] = 3;
  expect_error(unknown, "v.json: vehicles[1].speed: unknown key");
  nlohmann::json range = good;
  range["vehicles"][0]["max_speed_mps"] = -2;
  expect_error(range, "vehicles[0].max_speed_mps");
  nlohmann::json type = good;
  type["vehicles"][0]["altitude_m"] = "high";
  expect_error(type, "vehicles[0].altitude_m: expected a number");
  nlohmann::json home = good;
  home["vehicles"][0]["home"].erase("lat");
  expect_error(home, "vehicles[0].home.lat: missing");
  nlohmann::json wraps = good;
  wraps["vehicles"][0]["packages_per_trip"] = 4294967297LL;  // 2^32 + 1: an int would read 1
  expect_error(wraps, "vehicles[0].packages_per_trip: 4.29497e+09 is outside [1, 100]");
  nlohmann::json whole = good;
  whole["vehicles"][0]["packages_per_trip"] = 2.5;
  expect_error(whole, "vehicles[0].packages_per_trip: expected an integer");
  nlohmann::json twice = good;
  twice["vehicles"][1]["id"] = "uav1";
  expect_error(twice, "is used twice");
  nlohmann::json payload = good;
  payload["vehicles"][0]["payload"] = "parachute";
  expect_error(payload, "vehicles[0].payload");
}
