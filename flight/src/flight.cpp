// The project's flight folder (flight.json + frames.csv), and choosing a reader by content.
#include <sar/flight/dji.hpp>
#include <sar/flight/flight.hpp>
#include <sar/flight/video.hpp>
#include <sar/geo/error.hpp>
#include <sar/geo/geodesy.hpp>
#include <sar/geo/geojson.hpp>
#include <sar/geo/json_node.hpp>
#include <sar/geo/numbers.hpp>

#include "csv.hpp"

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <fstream>

namespace sar::flight {
namespace {

namespace fs = std::filesystem;

const std::vector<std::string> kFileColumns = {"thermal_file", "colour_file"};

// A file named by flight.json, relative to the flight's folder, that must exist.
fs::path file_in(const fs::path& dir, const std::string& name, const std::string& at) {
  if (name.empty()) throw InputError(at + ": empty file name");
  fs::path p = name;
  if (p.is_relative()) p = dir / p;
  require_regular_file(p, at + ": ");
  return fs::absolute(p).lexically_normal();
}

CameraSource camera_at(const geo::Node& n, const fs::path& dir, const fs::path& override_yaml) {
  CameraSource c;
  c.calibration = override_yaml.empty() ? file_in(dir, n.string("calibration"), n.at("calibration"))
                                        : fs::absolute(override_yaml);
  try {
    c.camera = geo::Camera::load_yaml(c.calibration);
  } catch (const InputError& e) {
    throw InputError(n.at("calibration") + ": " + e.what());
  }
  c.intrinsics_from = "calibration " + c.calibration.string();
  return c;
}

void read_thermal_settings(const geo::Node& n, const fs::path& dir, ThermalSettings& t) {
  t.encoding = geo::enum_of<ThermalEncoding>(
      {{ThermalEncoding::gray8, "gray8"}, {ThermalEncoding::gray16, "gray16"}, {ThermalEncoding::palette, "palette"}},
      n.string("encoding", "gray8"), n.at("encoding"));
  t.palette = n.string("palette", "auto");
  if (!n.has("mask")) return;
  const auto& m = n.json()["mask"];
  if (m.is_string()) {
    const std::string v = m.get<std::string>();
    t.mask = v == "auto" || v == "none" ? (v == "auto" ? "auto" : "") : file_in(dir, v, n.at("mask")).string();
  } else if (m.is_array()) {
    for (std::size_t i = 0; i < m.size(); ++i) {
      const std::string at = n.at("mask[" + std::to_string(i) + "]");
      if (!m[i].is_array() || m[i].size() != 4) throw InputError(at + ": expected [x, y, width, height] pixels");
      std::array<int, 4> r{};
      for (int k = 0; k < 4; ++k) {
        if (!m[i][k].is_number_integer() || m[i][k].get<long>() < 0 || m[i][k].get<long>() > 100'000)
          throw InputError(at + ": expected whole numbers of pixels in [0, 100000]");
        r[static_cast<std::size_t>(k)] = m[i][k].get<int>();
      }
      t.mask_rectangles.push_back(r);
    }
  } else {
    throw InputError(n.at("mask") + ": expected \"auto\", \"none\", a mask image or [[x, y, width, height], ...]");
  }
}

}  // namespace


const char* to_string(Pointing p) { return p == Pointing::ptu ? "ptu" : "gimbal_world"; }

const char* to_string(ThermalEncoding e) {
  switch (e) {
    case ThermalEncoding::gray8: return "gray8";
    case ThermalEncoding::gray16: return "gray16";
    case ThermalEncoding::palette: return "palette";
  }
  return "?";
}

const std::vector<std::string>& frame_columns(Pointing pointing) {
  static const std::vector<std::string> ptu = {"t_s",      "thermal_file", "colour_file", "lat_deg", "lon_deg",
                                               "alt_m",    "roll_deg",     "pitch_deg",   "yaw_deg", "pan_deg",
                                               "tilt_deg"};
  static const std::vector<std::string> gimbal = {"t_s",       "thermal_file",    "colour_file",      "lat_deg",
                                                  "lon_deg",   "alt_m",           "roll_deg",         "pitch_deg",
                                                  "yaw_deg",   "gimbal_roll_deg", "gimbal_pitch_deg", "gimbal_yaw_deg"};
  return pointing == Pointing::ptu ? ptu : gimbal;
}

Flight read_flight_folder(const fs::path& dir_in, const ReadOptions& options) {
  const fs::path dir = fs::absolute(dir_in).lexically_normal();
  const fs::path json_file = dir / "flight.json";
  const nlohmann::json doc = geo::parse_json(geo::read_text_file(json_file), json_file.string());
  const geo::Node n(doc, json_file.string() + ": flight");
  n.only({"format", "version", "vehicle_id", "start_utc", "altitude_datum", "geoid_offset_m", "ground_alt_m", "origin",
          "pointing", "cameras", "frames", "video", "truth", "mission", "notes"});
  if (n.string("format") != "sar-flight") throw InputError(n.at("format") + ": expected \"sar-flight\"");
  const long version = n.integer("version", 1, 1000, 1);
  if (version != 1) throw InputError(n.at("version") + ": version " + std::to_string(version) + " is newer than this reader (1)");

  Flight f;
  f.path = dir;
  f.kind = "sar-flight";
  f.vehicle_id = options.vehicle_id.empty() ? n.string("vehicle_id", "uav1") : options.vehicle_id;
  check_vehicle_id(f.vehicle_id, n.at("vehicle_id"));
  f.start_utc = n.string("start_utc", "");
  if (!f.start_utc.empty()) {
    int y = 0, mo = 0, d = 0, h = 0, mi = 0;
    double sec = 0;
    if (std::sscanf(f.start_utc.c_str(), "%4d-%2d-%2dT%2d:%2d:%lf", &y, &mo, &d, &h, &mi, &sec) != 6 || y < 1970 ||
        y > 2200 || mo < 1 || mo > 12 || d < 1 || d > 31 || h > 23 || mi > 59 || !(sec >= 0 && sec < 61))
      throw InputError(n.at("start_utc") + ": '" + f.start_utc.substr(0, 40) + "' is not an ISO 8601 UTC time");
  }
  f.datum.kind = geo::vertical_datum_kind(n.string("altitude_datum", "ellipsoid"), n.at("altitude_datum"));
  f.datum.geoid_offset_m = n.number("geoid_offset_m", -200, 200, 0.0);
  if (options.datum) f.datum = *options.datum;
  if (n.has("ground_alt_m"))
    f.ground_alt_m =
        f.datum.to_ellipsoid_m(n.number("ground_alt_m", geo::kLowestGround_m, geo::kHighestGround_m));
  if (options.ground_alt_m) f.ground_alt_m = f.datum.to_ellipsoid_m(*options.ground_alt_m);
  if (n.has("origin")) {
    const geo::Node o = n.object("origin");
    o.only({"lat", "lon", "alt_m"});
    f.origin = geo::Geodetic{o.number("lat", -90, 90), o.number("lon", -180, 180),
                             f.datum.to_ellipsoid_m(o.number("alt_m", -1000, 20000))};
  }
  f.pointing = geo::enum_of<Pointing>({{Pointing::ptu, "ptu"}, {Pointing::gimbal_world, "gimbal_world"}},
                                      n.string("pointing"), n.at("pointing"));
  const geo::Node cams = n.object("cameras");
  cams.only({"thermal", "colour"});
  const geo::Node th = cams.object("thermal");
  th.only({"calibration", "encoding", "palette", "mask"});
  f.thermal_camera = camera_at(th, dir, options.thermal_camera);
  read_thermal_settings(th, dir, f.thermal);
  if (cams.has("colour")) {
    const geo::Node co = cams.object("colour");
    co.only({"calibration", "offset_m"});
    f.colour_camera = camera_at(co, dir, options.colour_camera);
    const auto& off = co.array("offset_m");
    if (!off.empty()) {
      if (off.size() != 3) throw InputError(co.at("offset_m") + ": expected [forward, right, down] metres");
      for (int k = 0; k < 3; ++k) {
        if (!off[k].is_number() || !std::isfinite(off[k].get<double>()) || std::abs(off[k].get<double>()) > 5)
          throw InputError(co.at("offset_m") + "[" + std::to_string(k) + "]: expected a number within 5 m");
        f.colour_offset_m[k] = off[k].get<double>();
      }
    }
  }
  if (options.thermal_encoding) f.thermal.encoding = *options.thermal_encoding;
  if (!options.palette.empty()) f.thermal.palette = options.palette;
  if (!options.mask.empty()) f.thermal.mask = options.mask == "none" ? "" : options.mask;
  if (n.has("truth")) f.truth = file_in(dir, n.string("truth"), n.at("truth"));
  if (n.has("mission")) {
    f.mission = n.json()["mission"];
    if (!f.mission.is_object()) throw InputError(n.at("mission") + ": expected an object");
  }
  const auto& notes = n.array("notes");
  for (std::size_t i = 0; i < notes.size(); ++i) {
    if (!notes[i].is_string()) throw InputError(n.at("notes[" + std::to_string(i) + "]") + ": expected a string");
    f.notes.push_back(notes[i].get<std::string>());
  }

  if (n.has("video")) {
    if (n.has("frames")) throw InputError(n.at("video") + ": a flight has frames or a video, not both");
    const geo::Node v = n.object("video");
    v.only({"thermal", "colour", "telemetry", "time_offset_s", "max_telemetry_gap_s"});
    f.kind = "video";
    f.thermal_video = file_in(dir, v.string("thermal"), v.at("thermal"));
    if (v.has("colour")) f.colour_video = file_in(dir, v.string("colour"), v.at("colour"));
    f.time_offset_s = options.time_offset_s.value_or(v.number("time_offset_s", -1e6, 1e6, 0.0));
    f.max_telemetry_gap_s = options.max_telemetry_gap_s.value_or(v.number("max_telemetry_gap_s", 1e-3, 3600, 1.0));
    const fs::path telemetry = options.telemetry.empty() ? file_in(dir, v.string("telemetry"), v.at("telemetry"))
                                                         : fs::absolute(options.telemetry);
    attach_telemetry(f, telemetry);
    return f;
  }

  const fs::path frames_file = file_in(dir, n.string("frames", "frames.csv"), n.at("frames"));
  const csv::Table table = csv::read(frames_file);
  csv::check_columns(table, f.pointing, kFileColumns);
  if (!table.has("thermal_file")) throw InputError(frames_file.string() + ": column thermal_file is missing");
  const std::size_t thermal_col = table.columns.at("thermal_file");
  const std::optional<std::size_t> colour_col =
      table.has("colour_file") ? std::optional<std::size_t>(table.columns.at("colour_file")) : std::nullopt;
  if (f.colour_camera && !colour_col)
    throw InputError(frames_file.string() +
                     ": flight.json has a colour camera but there is no colour_file column");
  for (const auto& row : table.rows) {
    FrameRecord r;
    r.source = frames_file.filename().string() + " line " + std::to_string(row.line);
    auto relative = [&](const std::string& cell) { return cell.empty() ? fs::path() : (dir / cell).lexically_normal(); };
    r.thermal_file = relative(row.cells[thermal_col]);
    if (colour_col) r.colour_file = relative(row.cells[*colour_col]);
    if (r.thermal_file.empty()) r.problem = "bad value: " + r.source + ", column thermal_file: empty";
    if (const auto s = csv::parse_state(table, row, f.pointing, r.problem); s && r.problem.empty()) {
      r.t_s = s->t_s;
      r.position = s->position;
      r.position.alt_m = f.datum.to_ellipsoid_m(r.position.alt_m);
      r.vehicle = s->vehicle;
      r.ptu = s->ptu;
      r.gimbal = s->gimbal;
    }
    f.frames.push_back(std::move(r));
  }
  mark_times_out_of_order(f.frames, "column t_s");
  mark_position_jumps(f.frames);
  return f;
}

void mark_times_out_of_order(std::vector<FrameRecord>& frames, const std::string& what) {
  std::vector<std::size_t> usable;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    if (!frames[i].problem.empty()) continue;
    if (std::isfinite(frames[i].t_s))
      usable.push_back(i);
    else
      frames[i].problem = "bad value: " + frames[i].source + ", " + what + ": not a finite time";
  }
  // From the last frame back: the longest strictly rising run starting at each (patience sorting
  // on the negated times), then the earliest run of the longest length, front to back.
  std::vector<int> run_from(usable.size());
  std::vector<double> tails;  // tails[k]: minus the latest start time of a rising run of k + 1 frames
  for (std::size_t u = usable.size(); u-- > 0;) {
    const double x = -frames[usable[u]].t_s;
    const auto at = std::lower_bound(tails.begin(), tails.end(), x);
    run_from[u] = static_cast<int>(at - tails.begin()) + 1;
    if (at == tails.end())
      tails.push_back(x);
    else
      *at = x;
  }
  int need = static_cast<int>(tails.size());
  double kept_s = -INFINITY;
  for (std::size_t u = 0; u < usable.size(); ++u) {
    FrameRecord& r = frames[usable[u]];
    if (need > 0 && run_from[u] == need && r.t_s > kept_s) {
      kept_s = r.t_s;
      --need;
    } else if (!(r.t_s > kept_s)) {
      r.problem = "time backwards: " + r.source + ", " + what + ": " + geo::format_number(r.t_s) +
                  " s is not after the previous frame's " + geo::format_number(kept_s) + " s";
    } else {
      r.problem = "time out of order: " + r.source + ", " + what + ": " + geo::format_number(r.t_s) +
                  " s is after frames that follow it (the flight's times rise without it)";
    }
  }
}

void mark_position_jumps(std::vector<FrameRecord>& frames) {
  std::vector<std::size_t> usable;
  for (std::size_t i = 0; i < frames.size(); ++i)
    if (frames[i].problem.empty()) usable.push_back(i);
  if (usable.size() < 2) return;
  const geo::LocalFrame local(frames[usable.front()].position);
  std::vector<Eigen::Vector3d> at(usable.size());
  for (std::size_t u = 0; u < usable.size(); ++u) at[u] = local.to_ned(frames[usable[u]].position);
  const auto within_reach = [&](std::size_t from, std::size_t to) {
    const double dt_s = frames[usable[to]].t_s - frames[usable[from]].t_s;
    return (at[to] - at[from]).norm() <= kPositionNoise_m + kFastest_mps * dt_s;
  };
  // The longest chain ending at each frame, from the kLookBack frames before it (a glitch of more
  // frames than that, 80 s at 25 Hz, splits the flight, and the longer part stays).
  constexpr std::size_t kLookBack = 2048;
  std::vector<int> chain(usable.size(), 1);
  std::vector<std::ptrdiff_t> before(usable.size(), -1);
  for (std::size_t u = 1; u < usable.size(); ++u)
    for (std::size_t v = u; v-- > 0 && u - v <= kLookBack;)
      if (chain[v] + 1 > chain[u] && within_reach(v, u))
        chain[u] = chain[v] + 1, before[u] = static_cast<std::ptrdiff_t>(v);
  std::ptrdiff_t last =
      static_cast<std::ptrdiff_t>(std::max_element(chain.begin(), chain.end()) - chain.begin());
  std::vector<bool> on_track(usable.size(), false);
  for (std::ptrdiff_t u = last; u >= 0; u = before[static_cast<std::size_t>(u)])
    on_track[static_cast<std::size_t>(u)] = true;
  std::ptrdiff_t kept = -1;
  for (std::size_t u = 0; u < usable.size(); ++u) {
    if (on_track[u]) {
      kept = static_cast<std::ptrdiff_t>(u);
      continue;
    }
    // Measured from the track's frame before it (or after it, at the start of the flight).
    std::size_t ref = kept >= 0 ? static_cast<std::size_t>(kept) : u;
    if (kept < 0)
      while (!on_track[ref]) ++ref;
    FrameRecord& r = frames[usable[u]];
    r.problem = "position jump: " + r.source + ": " +
                geo::format_number(std::round((at[u] - at[ref]).norm())) + " m from the flight's track in " +
                geo::format_number(std::abs(r.t_s - frames[usable[ref]].t_s)) + " s (more than " +
                geo::format_number(kPositionNoise_m) + " m and " + geo::format_number(kFastest_mps) +
                " m/s): a receiver's glitch or a position written wrong";
  }
}

std::vector<fs::path> flights_in(const fs::path& dir) {
  std::vector<fs::path> out;
  std::error_code ec;
  if (!fs::is_directory(dir, ec) || fs::exists(dir / "flight.json", ec)) return out;
  for (const auto& e : fs::directory_iterator(dir, ec))
    if (e.is_directory(ec) && fs::is_regular_file(e.path() / "flight.json", ec)) out.push_back(fs::absolute(e.path()));
  std::sort(out.begin(), out.end());
  return out;
}

Flight read_flight(const fs::path& path, const ReadOptions& options) {
  std::error_code ec;
  const auto status = fs::status(path, ec);
  if (ec && ec != std::errc::no_such_file_or_directory) throw InputError(path.string() + ": " + ec.message());
  if (fs::is_directory(status)) {
    const bool has_json = fs::exists(path / "flight.json", ec);
    if (ec) throw InputError((path / "flight.json").string() + ": " + ec.message());
    return has_json ? read_flight_folder(path, options) : read_dji_folder(path, options);
  }
  if (fs::is_regular_file(status)) return read_video_flight(path, options);
  throw InputError(path.string() + ": no such file or folder");
}

}  // namespace sar::flight
