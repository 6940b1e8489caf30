// `sar detect FLIGHT... --out DIR`: the job after landing. Each FLIGHT is a recorded flight folder
// (docs/flight-format.md, or a --record folder of several), a folder of DJI stills as the drone
// wrote it, or a video with its telemetry; they are replayed through the same stages as a live
// mission (mission_run.hpp) with the replay platform, so a post-flight run and the live run are
// one path.
#include "mission.hpp"
#include "mission_run.hpp"

#include <sar/executive/commands.hpp>
#include <sar/flight/flight.hpp>
#include <sar/flight/video.hpp>
#include <sar/geo/dem.hpp>
#include <sar/geo/error.hpp>
#include <sar/geo/geodesy.hpp>
#include <sar/geo/geojson.hpp>
#include <sar/geo/json_node.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <optional>

namespace sar::executive {
namespace {

namespace fs = std::filesystem;

struct DetectOptions {
  std::vector<std::string> flights;
  RunOptions run;
  std::string dem, dem_datum = "ellipsoid";
  double dem_geoid_offset_m = 0;
  std::vector<std::string> excluded;
  std::string model, config;
  bool night = false;
  // How to read the recordings (flight::ReadOptions).
  std::string telemetry, thermal_camera, colour_camera, palette, mask, vehicle, altitude_datum;
  std::optional<double> time_offset_s, max_gap_s, geoid_offset_m, ground_alt_m;
};

nlohmann::json read_json_file(const fs::path& file, const std::string& what) {
  return geo::parse_json(geo::read_text_file(file), what + " " + file.string());
}

// What the replay platform is told of one flight: its path and how to read it.
nlohmann::json flight_entry(const fs::path& path, const DetectOptions& o) {
  nlohmann::json e = {{"path", fs::absolute(path).string()}};
  if (!o.vehicle.empty()) e["vehicle"] = o.vehicle;
  if (!o.telemetry.empty()) e["telemetry"] = fs::absolute(o.telemetry).string();
  if (o.time_offset_s) e["time_offset_s"] = *o.time_offset_s;
  if (o.max_gap_s) e["max_telemetry_gap_s"] = *o.max_gap_s;
  if (!o.thermal_camera.empty()) e["thermal_camera"] = fs::absolute(o.thermal_camera).string();
  if (!o.colour_camera.empty()) e["colour_camera"] = fs::absolute(o.colour_camera).string();
  if (!o.palette.empty()) e["palette"] = o.palette;
  if (!o.mask.empty()) e["mask"] = o.mask == "auto" || o.mask == "none" ? o.mask : fs::absolute(o.mask).string();
  if (!o.altitude_datum.empty()) e["altitude_datum"] = o.altitude_datum;
  if (o.geoid_offset_m) e["geoid_offset_m"] = *o.geoid_offset_m;
  if (o.ground_alt_m) e["ground_alt_m"] = *o.ground_alt_m;
  return e;
}

flight::ReadOptions read_options(const DetectOptions& o) {
  flight::ReadOptions r;
  r.vehicle_id = o.vehicle;
  r.telemetry = o.telemetry;
  r.time_offset_s = o.time_offset_s;
  r.max_telemetry_gap_s = o.max_gap_s;
  r.thermal_camera = o.thermal_camera;
  r.colour_camera = o.colour_camera;
  r.palette = o.palette;
  r.mask = o.mask;
  if (!o.altitude_datum.empty() || o.geoid_offset_m)
    r.datum = geo::VerticalDatum{geo::vertical_datum_kind(o.altitude_datum.empty() ? "ellipsoid" : o.altitude_datum,
                                                          "--altitude-datum"),
                                 o.geoid_offset_m.value_or(0.0)};
  r.ground_alt_m = o.ground_alt_m;
  return r;
}

// The map's name when the recording has none: "detect <folder>", a line of text of a title's length
// (a folder's name may hold control characters and run to 255 bytes), cut between characters.
std::string detect_name(const fs::path& flight) {
  std::string name = "detect " + flight.filename().string();
  for (char& c : name)
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) c = '?';
  if (name.size() > 120) {
    std::size_t cut = 120;
    while (cut > 0 && (static_cast<unsigned char>(name[cut]) & 0xC0) == 0x80)
      --cut;  // not inside a UTF-8 character
    name = name.substr(0, cut) + "...";
  }
  return name;
}

// An option meant for another kind of recording would be ignored without a word: it is refused.
void refuse_inapplicable_options(const flight::Flight& f, const DetectOptions& o) {
  if (f.kind != "video")
    for (const auto& [given, option] : {std::pair{!o.telemetry.empty(), "--telemetry"},
                                        std::pair{o.time_offset_s.has_value(), "--time-offset"},
                                        std::pair{o.max_gap_s.has_value(), "--max-telemetry-gap"}})
      if (given)
        throw InputError(std::string(option) + ": applies to a video; " + f.path.string() + " is a " +
                         f.kind + " recording, whose frames carry their own poses");
  if (!o.palette.empty() && f.thermal.encoding != flight::ThermalEncoding::palette)
    throw InputError("--palette: applies to false-colour thermal frames; those of " + f.path.string() +
                     " are " + flight::to_string(f.thermal.encoding));
}

// Keys of `over` replace those of `base`, one level down (thermal, classifier, ...).
void merge_into(nlohmann::json& base, const nlohmann::json& over) {
  for (const auto& [k, v] : over.items()) {
    if (v.is_object() && base.contains(k) && base[k].is_object()) {
      for (const auto& [k2, v2] : v.items()) base[k][k2] = v2;
    } else {
      base[k] = v;
    }
  }
}

// Where a flight was: the median latitude and longitude of its usable poses (a video's telemetry),
// so that one glitched fix cannot carry the map's origin or the flat ground kilometres away.
std::optional<geo::Geodetic> median_position(const flight::Flight& f) {
  std::vector<double> lat, lon;
  for (const auto& r : f.frames)
    if (r.problem.empty()) lat.push_back(r.position.lat_deg), lon.push_back(r.position.lon_deg);
  if (lat.empty() && f.kind == "video" && f.telemetry)
    for (const auto& s : f.telemetry->samples())
      lat.push_back(s.position.lat_deg), lon.push_back(s.position.lon_deg);
  if (lat.empty()) return std::nullopt;
  auto median = [](std::vector<double>& v) {
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
    return v[v.size() / 2];
  };
  return geo::Geodetic{median(lat), median(lon), 0.0};
}

// The median time between consecutive usable frames of the flights (0 for video: unknown ahead).
double median_interval_s(const std::vector<flight::Flight>& flights) {
  std::vector<double> dt;
  for (const auto& f : flights) {
    double last = NAN;
    for (const auto& r : f.frames) {
      if (!r.problem.empty()) continue;
      if (std::isfinite(last) && r.t_s > last) dt.push_back(r.t_s - last);
      last = r.t_s;
    }
  }
  if (dt.empty()) return 0.0;
  std::nth_element(dt.begin(), dt.begin() + static_cast<long>(dt.size() / 2), dt.end());
  return dt[dt.size() / 2];
}

// A flight's first pose and up to 1 MiB of its first image: two flights never begin at the same
// place with the same bytes (two vehicles are apart, a sensor is noisy), a copy of one always does.
std::string first_pose_and_image(const flight::Flight& f) {
  fs::path file = f.thermal_video;
  std::optional<geo::Geodetic> at;
  if (f.telemetry && !f.telemetry->samples().empty()) at = f.telemetry->samples().front().position;
  for (const auto& r : f.frames)
    if (!at && !r.thermal_file.empty() && r.problem.empty()) {
      file = r.thermal_file;
      at = r.position;
    }
  std::error_code ec;
  if (!at || file.empty() || !fs::is_regular_file(file, ec)) return {};
  std::ifstream in(file, std::ios::binary);
  std::string bytes(1u << 20, '\0');
  in.read(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  bytes.resize(static_cast<std::size_t>(std::max<std::streamsize>(in.gcount(), 0)));
  char pose[96];
  std::snprintf(pose, sizeof pose, "%.9f %.9f %.4f|", at->lat_deg, at->lon_deg, at->alt_m);
  return pose + bytes;
}

int run_detect(DetectOptions o) {
  // The flights, read here for what the mission needs (cameras, ground, origin); the replay
  // platform reads them again to serve their frames.
  std::vector<flight::Flight> flights;
  nlohmann::json entries = nlohmann::json::array();
  // One recording given twice would be two vehicles seeing the same place at the same time, and
  // the merged map would add up their views: a body confirmed that neither confirmed.
  std::map<fs::path, std::string> given;
  for (const auto& f : o.flights) {
    const auto several = flight::flights_in(f);
    for (const auto& p : several.empty() ? std::vector<fs::path>{fs::path(f)} : several) {
      std::error_code ec;
      const fs::path same = fs::weakly_canonical(p, ec);
      if (!ec && !given.emplace(same, p.string()).second)
        throw InputError("sar detect: " + p.string() + " is the flight " + given[same] + " given again");
      flights.push_back(flight::read_flight(p, read_options(o)));
      refuse_inapplicable_options(flights.back(), o);
      entries.push_back(flight_entry(p, o));
    }
  }
  // ... and so would a copy of it under another name.
  std::map<std::size_t, std::size_t> beginnings;  // hash of the first pose and image -> flight
  for (std::size_t i = 0; i < flights.size(); ++i) {
    const std::string bytes = first_pose_and_image(flights[i]);
    if (bytes.empty()) continue;
    const auto [at, fresh] = beginnings.emplace(std::hash<std::string>{}(bytes), i);
    if (!fresh && first_pose_and_image(flights[at->second]) == bytes)
      throw InputError("sar detect: " + flights[i].path.string() +
                       " begins at the same pose with the same image as " +
                       flights[at->second].path.string() + ": one recording given twice (a copy)");
  }
  if (flights.empty()) throw InputError("sar detect: no flight given");
  // Recordings that do not name their vehicle (stills, video) get one id each.
  std::map<std::string, int> seen;
  for (std::size_t i = 0; i < flights.size(); ++i) {
    const int n = ++seen[flights[i].vehicle_id];
    if (n > 1 && flights[i].kind != "sar-flight") {
      flights[i].vehicle_id += "-" + std::to_string(n);
      entries[i]["vehicle"] = flights[i].vehicle_id;
    }
  }
  OutputFolder folder(o.run.out);
  const fs::path out = folder.dir();

  // The map's frame: the first flight's own origin, or the middle of its usable poses over its ground.
  const flight::Flight& first = flights.front();
  geo::Geodetic origin;
  if (first.origin) {
    origin = *first.origin;
  } else {
    const auto at_or_none = median_position(first);
    if (!at_or_none) throw InputError(first.path.string() + ": no frame with a usable pose");
    const geo::Geodetic at = *at_or_none;
    double ground = NAN;
    if (first.ground_alt_m) {
      ground = *first.ground_alt_m;
    } else if (!o.dem.empty()) {
      const geo::LocalFrame probe({at.lat_deg, at.lon_deg, 0.0});
      const geo::TerrainGrid dem = geo::load_dem(o.dem, probe, {geo::vertical_datum_kind(o.dem_datum, "--dem-datum"),
                                                                o.dem_geoid_offset_m});
      ground = dem.height_up_m(0, 0);
    }
    if (!std::isfinite(ground))
      throw InputError(first.path.string() + ": the ground's height is not known: give --ground-alt (above the "
                                             "flight's altitude datum) or --dem");
    origin = {at.lat_deg, at.lon_deg, ground};
  }

  nlohmann::json mission = {
      {"name", first.mission.value("name", detect_name(first.path))},
      {"origin", {{"lat", origin.lat_deg}, {"lon", origin.lon_deg}, {"alt_m", origin.alt_m}}},
      {"platform", {{"plugin", "replay"}, {"config", {{"flights", entries}}}}}};
  if (first.mission.contains("search_area") && !first.mission["search_area"].is_null())
    mission["search_area"] = first.mission["search_area"];
  // Excluded regions: those given, else those the recording mission had.
  nlohmann::json excluded = nlohmann::json::array();
  for (const auto& f : o.excluded) excluded.push_back(fs::absolute(f).string());
  if (o.excluded.empty() && first.mission.contains("excluded_regions")) excluded.push_back(first.mission["excluded_regions"]);
  mission["excluded_regions"] = excluded;
  // Detection keys: the recording's, then --config's, then the flags.
  nlohmann::json detection = first.mission.value("detection", nlohmann::json::object());
  if (!o.config.empty()) {
    // An object of detection keys; `null`, `[]` or a string would be no keys, silently.
    const nlohmann::json config = read_json_file(o.config, "--config");
    if (!config.is_object())
      throw InputError("--config " + o.config +
                       ": expected an object of detection keys (docs/detection-config.md), not " +
                       std::string(config.type_name()));
    merge_into(detection, config);
  }
  if (!o.model.empty()) detection["thermal_model"] = fs::absolute(o.model).string();
  if (o.night) detection["thermal"]["night"] = true;
  mission["detection"] = detection;
  nlohmann::json saliency = first.mission.value("saliency", nlohmann::json::object());
  // Stills come seconds apart: a frame then stands for its whole interval, which the default
  // gap (made for video) would cut to half a second, so that no location could ever be in view
  // for the minimum observation time. The gap follows the recording unless the mission set it.
  if (const double dt = median_interval_s(flights); dt > 0 && !saliency.contains("max_gap_s")) {
    // ... but never so long that fewer than three frames could make the minimum observation time.
    const double min_observation_s = saliency.value("min_observation_s", db::SaliencyRule{}.min_observation_s);
    saliency["max_gap_s"] = std::clamp(std::min(1.5 * dt, min_observation_s / 3), 0.5, 10.0);
    if (!saliency.contains("first_frame_dt_s")) saliency["first_frame_dt_s"] = std::clamp(dt, 0.04, 1.0);
  }
  if (!saliency.empty()) mission["saliency"] = saliency;
  mission["detector"] = {{"plugin", "body_detector"}, {"config", first.mission.value("detector", nlohmann::json::object())}};
  if (!o.dem.empty())
    mission["terrain"] = {{"file", fs::absolute(o.dem).string()}, {"altitude_datum", o.dem_datum},
                          {"geoid_offset_m", o.dem_geoid_offset_m}};

  // One vehicle per flight, at the map's ground, with the cameras the flight was read with (a
  // camera from EXIF is written out, so the report's folder says exactly what was used).
  const fs::path cameras = out / "cameras";
  fs::create_directories(cameras);
  nlohmann::json vehicles = nlohmann::json::array();
  for (const auto& f : flights) {
    auto yaml = [&](const flight::CameraSource& c, const std::string& role) {
      const fs::path file = cameras / (f.vehicle_id + "-" + role + ".yaml");
      c.camera->save_yaml(file);
      return file.string();
    };
    if (!f.thermal_camera.camera) throw InputError(f.path.string() + ": the thermal camera is not known");
    const std::string thermal = yaml(f.thermal_camera, "thermal");
    const std::string colour = f.colour_camera && f.colour_camera->camera ? yaml(*f.colour_camera, "colour") : thermal;
    // Home, where the flat ground lies, is under the middle of the flight: at an origin kilometres off
    // the plane at the origin's height is the Earth's curvature off under the flight (8 m at 10 km).
    const geo::Geodetic start = median_position(f).value_or(origin);
    vehicles.push_back(
        {{"id", f.vehicle_id},
         {"home",
          {{"lat", start.lat_deg}, {"lon", start.lon_deg}, {"alt_m", f.ground_alt_m.value_or(origin.alt_m)}}},
         {"altitude_m", 50.0},
         {"thermal_camera", thermal},
         {"colour_camera", colour},
         {"colour_offset_m", {f.colour_offset_m.x(), f.colour_offset_m.y(), f.colour_offset_m.z()}}});
  }
  mission["vehicles"] = vehicles;
  // Named after the first flight: its origin, search area and keys are what the mission is made of.
  Mission m = parse_mission(mission, "sar detect of " + first.path.string(), fs::current_path());
  m.file = first.path;
  o.run.command = "detect";
  const int code = run_mission(m, o.run, folder);
  // A recording none of whose frames could be used is no result: say why, as bad input.
  std::ifstream in(out / "report.json");
  const nlohmann::json report = nlohmann::json::parse(in);
  if (code == 0 && report.value("frames_processed", 0L) == 0) {
    std::string reasons;
    for (const auto& v : report["vehicles"])
      for (const auto& [k, n] : v["drop_reasons"].items())
        reasons += std::string(reasons.empty() ? "" : "; ") + n.dump() + " x " +
                   v["drop_examples"].value(k, k).substr(0, 300);
    throw InputError("no frame of the recording could be used (" + (reasons.empty() ? std::string("none in it") : reasons) +
                     "); all of them in " + (out / "mission.log").string());
  }
  return code;
}

}  // namespace

void add_detect_command(CLI::App& app, Action& action, Evaluator evaluator) {
  auto o = std::make_shared<DetectOptions>();
  o->run.evaluate_truth = evaluator;
  CLI::App* cmd = app.add_subcommand(
      "detect", "Detect bodies in recorded flights after landing (docs/flight-format.md): a flight folder, a --record "
                "folder, a folder of DJI stills, or a video with --telemetry");
  cmd->add_option("FLIGHT", o->flights, "flight folder(s), DJI stills folder(s) or a video")->required();
  cmd->add_option("--out", o->run.out, "output directory (new or empty)")->required();
  cmd->add_option("--dem", o->dem, "a GeoTIFF DEM/DSM: every candidate is located by ray casting on it");
  cmd->add_option("--dem-datum", o->dem_datum, "heights of --dem: ellipsoid or orthometric")
      ->check(CLI::IsMember({"ellipsoid", "orthometric"}));
  cmd->add_option("--dem-geoid-offset-m", o->dem_geoid_offset_m, "orthometric --dem: the geoid's height above the ellipsoid")
      ->check(finite_number() & CLI::Range(-200.0, 200.0));
  cmd->add_option("--excluded", o->excluded, "GeoJSON of excluded regions (default: the recording mission's)");
  cmd->add_option("--model", o->model, "a thermal region model (sar train thermal)");
  cmd->add_option("--config", o->config, "detection keys as in a mission's `detection` (docs/detection-config.md)");
  cmd->add_flag("--night", o->night, "a flight by night: the region model's night threshold");
  cmd->add_option("--telemetry", o->telemetry, "video: the telemetry CSV (default: beside it, same name)");
  cmd->add_option("--time-offset", o->time_offset_s, "video: seconds added to telemetry times to put them on the video's")
      ->check(finite_number() & CLI::Range(-1e6, 1e6));
  cmd->add_option("--max-telemetry-gap", o->max_gap_s, "video: frames between samples farther apart are dropped (s)")
      ->check(finite_number() & CLI::Range(1e-3, 3600.0));
  cmd->add_option("--thermal-camera", o->thermal_camera, "calibration YAML of the thermal camera (instead of EXIF)");
  cmd->add_option("--colour-camera", o->colour_camera, "calibration YAML of the colour camera (instead of EXIF)");
  cmd->add_option("--palette", o->palette, "false-colour thermal: auto, or ironbow, white_hot, black_hot, rainbow, arctic, lava");
  cmd->add_option("--mask", o->mask, "pixels not of the scene: auto, none, or a mask image");
  cmd->add_option("--vehicle", o->vehicle, "the vehicle id of a flight (default: the flight's, or uav1)")
      ->check([](const std::string& id) {
        try {
          flight::check_vehicle_id(id, "--vehicle");
        } catch (const InputError& e) {
          return std::string(e.what());
        }
        return std::string();
      });
  cmd->add_option("--altitude-datum", o->altitude_datum, "the recordings' altitudes: ellipsoid or orthometric")
      ->check(CLI::IsMember({"ellipsoid", "orthometric"}));
  cmd->add_option("--geoid-offset-m", o->geoid_offset_m, "orthometric altitudes: the geoid's height above the ellipsoid")
      ->check(finite_number() & CLI::Range(-200.0, 200.0));
  cmd->add_option("--ground-alt", o->ground_alt_m,
                  "the ground's height (the recordings' datum) when they do not say")
      ->check(finite_number() & CLI::Range(geo::kLowestGround_m, geo::kHighestGround_m));
  cmd->add_flag("--quiet", o->run.quiet, "no progress or summary");
  add_output_options(cmd, o->run);
  cmd->add_flag("--json", o->run.json, "print report.json at the end");
  cmd->callback([&action, o] { action = [o] { return run_detect(*o); }; });
}

}  // namespace sar::executive
