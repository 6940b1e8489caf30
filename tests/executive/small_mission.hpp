// A small simulated search that the executive's tests fly: two persons on grass beside a gravel
// track and a warm car, in a 30 x 36 m area flown at 30 m by one helicopter.
#pragma once

#include <sar/geo/geodesy.hpp>

#include "run_sar.hpp"
#include "test_data.hpp"

#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

namespace sar::test {

inline const sar::geo::Geodetic kOrigin{55.7030, 13.4050, 60.0};
inline const std::string kCamera = std::string(SAR_SOURCE_DIR) + "/data/cameras/pal-50deg.yaml";

inline nlohmann::json lat_lon(double north_m, double east_m) {
  const sar::geo::Geodetic g = sar::geo::LocalFrame(kOrigin).to_geodetic({north_m, east_m, 0.0});
  return {{"lat", g.lat_deg}, {"lon", g.lon_deg}};
}

inline nlohmann::json ring(const std::vector<std::pair<double, double>>& ne) {
  nlohmann::json r = nlohmann::json::array();
  for (const auto& [n, e] : ne) {
    const nlohmann::json p = lat_lon(n, e);
    r.push_back({p["lon"], p["lat"]});
  }
  r.push_back(r.front());
  return {r};
}

inline void write(const std::filesystem::path& file, const nlohmann::json& j) { std::ofstream(file) << j.dump(1); }

// Two persons on grass beside a gravel track, a warm car; a 30 x 36 m area flown at 30 m.
struct SmallMission {
  std::filesystem::path dir, world, mission;
  nlohmann::json doc;
  explicit SmallMission(const std::string& name) : dir(sar::test::scratch_dir(name)) {
    nlohmann::json b1 = lat_lon(12, 10), b2 = lat_lon(21, 26), car = lat_lon(6, 30);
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
    nlohmann::json home = lat_lon(-6, 0);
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
           {"platform", {{"plugin", "sim_platform"}, {"config", {{"world", "world.json"}}}}},
           {"delivery", {{"base", home}}}};
    mission = dir / "mission.json";
  }
  CommandResult run(const std::string& out = "out", const std::string& extra = "") {
    write(mission, doc);
    return sar_run("mission run " + mission.string() + " --out " + (dir / out).string() + " --quiet " + extra);
  }
  nlohmann::json report(const std::string& out = "out") const {
    std::ifstream in(dir / out / "report.json");
    return nlohmann::json::parse(in);
  }
  void use_test_plugins() { doc["plugin_dirs"] = {SAR_TEST_PLUGIN_DIR, SAR_PLUGIN_DIR}; }
};

}  // namespace sar::test
