// The replay platform plugin: recorded flights (flight/: the project's folders, DJI stills, video
// with telemetry) served to the executive on their own clock, frame by frame, as a live platform
// would. No route is flown: the recorded track is what was flown. Config keys: docs/plugins.md.
#include <sar/flight/source.hpp>
#include <sar/geo/geodesy.hpp>
#include <sar/geo/geojson.hpp>
#include <sar/geo/json_node.hpp>
#include <sar/geo/numbers.hpp>
#include <sar/plugin_sdk.hpp>

#include <nlohmann/json.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/core/utils/logger.hpp>

#include <algorithm>
#include <fstream>
#include <map>

namespace {

using namespace sar;
namespace fs = std::filesystem;

sar_image_view view_of(const cv::Mat& m) {
  sar_image_view v{};
  if (m.empty()) return v;
  v.data = m.data;
  v.width_px = m.cols;
  v.height_px = m.rows;
  v.stride_bytes = static_cast<int32_t>(m.step[0]);
  v.format = m.type() == CV_8UC1 ? SAR_PIXEL_GRAY8 : m.type() == CV_16UC1 ? SAR_PIXEL_GRAY16 : SAR_PIXEL_BGR8;
  return v;
}

// Two truth files' positions of one body this far apart are two truths.
constexpr double kSameBody_m = 0.05;

// How far from the map's origin a frame may be.
constexpr double kMaxRange_m = 50'000.0;

struct Vehicle {
  std::unique_ptr<flight::FrameSource> source;
  flight::LoadedFrame current;  // its images stay valid until this vehicle's next call
  double last_t_s = 0;
};

class ReplayPlatform {
 public:
  ReplayPlatform(const std::string& config_text, plugin::EventSink sink) : sink_(sink) {
    cv::setNumThreads(1);  // one thread per vehicle already (sim_platform says why)
    // What a decoder has to say of a bad image is in the frame's drop reason, not on the terminal.
    cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_ERROR);
    try {
      const nlohmann::json doc = geo::parse_json(config_text, "replay config");
      configure(geo::Node(doc, "replay"));
    } catch (const InputError& e) {
      throw plugin::BadInput(e.what());
    }
  }

  int add_vehicle(const sar_platform_vehicle& in) {
    const std::string id = in.id ? in.id : "";
    auto it = std::find_if(flights_.begin(), flights_.end(), [&](const flight::Flight& f) { return f.vehicle_id == id; });
    if (it == flights_.end()) {
      std::string ids;
      for (const auto& f : flights_) ids += (ids.empty() ? "" : ", ") + f.vehicle_id;
      throw plugin::BadInput("vehicle " + id + ": no recorded flight of it (the recordings are of " + ids + ")");
    }
    for (const auto& v : vehicles_)
      if (v->source->flight().vehicle_id == id) throw plugin::BadInput("vehicle " + id + ": added twice");
    auto v = std::make_unique<Vehicle>();
    try {
      v->source = std::make_unique<flight::FrameSource>(*it);
    } catch (const InputError& e) {
      throw plugin::BadInput(e.what());
    }
    for (const auto& note : it->notes) info(id + ": " + note);
    for (const auto& note : v->source->notes()) info(id + ": " + note);
    info(id + ": " + it->kind + " " + it->path.string() + ", " + std::to_string(v->source->expected_frames()) +
         " frames, thermal " + it->thermal_camera.intrinsics_from +
         (it->colour_camera ? "" : "; no colour camera: thermal-only"));
    vehicles_.push_back(std::move(v));
    return static_cast<int>(vehicles_.size()) - 1;
  }

  sar_status next_frame(int index, sar_frame& out) {
    if (index < 0 || index >= static_cast<int>(vehicles_.size()))
      throw plugin::BadInput("no vehicle " + std::to_string(index));
    Vehicle& v = *vehicles_[static_cast<std::size_t>(index)];
    auto next = v.source->next();
    out = sar_frame{};
    if (!next) return SAR_END;
    v.current = std::move(*next);
    const flight::FrameRecord& r = v.current.record;
    out.frame_index = v.current.index;
    out.state.t_s = std::isfinite(r.t_s) ? r.t_s : v.last_t_s;
    if (!v.current.dropped.empty()) throw plugin::NoFrame(v.current.dropped);  // no location from a bad row
    v.last_t_s = r.t_s;
    const Eigen::Vector3d ned = frame_.to_ned(r.position);
    // The map is a local frame: a frame of another place (a still of another survey in the
    // folder, a position typed wrong) would be placed kilometres off on it.
    if (ned.head<2>().norm() > kMaxRange_m)
      throw plugin::NoFrame("other place: " + r.source + ": " + geo::format_number(ned.head<2>().norm() / 1000) +
                            " km from the map's origin (more than " + geo::format_number(kMaxRange_m / 1000) + " km)");
    sar_vehicle_state& s = out.state;
    s.north_m = ned.x();
    s.east_m = ned.y();
    s.down_m = ned.z();
    s.roll_rad = r.vehicle.roll_rad;
    s.pitch_rad = r.vehicle.pitch_rad;
    s.yaw_rad = r.vehicle.yaw_rad;
    s.pan_rad = r.ptu.pan_rad;
    s.tilt_rad = r.ptu.tilt_rad;
    s.route_index = -1;
    s.airborne = 1;
    if (v.source->flight().pointing == flight::Pointing::gimbal_world) {
      out.gimbal_world = 1;
      out.gimbal_roll_rad = r.gimbal.roll_rad;
      out.gimbal_pitch_rad = r.gimbal.pitch_rad;
      out.gimbal_yaw_rad = r.gimbal.yaw_rad;
    }
    out.thermal = view_of(v.current.thermal);
    out.colour = view_of(v.current.colour);
    return SAR_OK;
  }

  std::optional<std::size_t> truth(sar_truth_body* out, std::size_t capacity) const {
    if (!has_truth_) return std::nullopt;  // a real recording: nothing to evaluate against
    std::size_t n = 0;
    for (const auto& b : truth_) {
      if (n < capacity) {
        sar_truth_body& t = out[n];
        t = sar_truth_body{};
        plugin::write_message(t.id, sizeof t.id, b.id);
        const Eigen::Vector3d ned = frame_.to_ned({b.lat_deg, b.lon_deg, frame_.origin().alt_m});
        t.north_m = ned.x();
        t.east_m = ned.y();
        t.lat_deg = b.lat_deg;
        t.lon_deg = b.lon_deg;
        t.dummy = b.dummy ? 1 : 0;
      }
      ++n;
    }
    return n;
  }

  bool flies_routes() const { return false; }
  long frames_expected(int index) const {
    if (index < 0 || index >= static_cast<int>(vehicles_.size())) return -1;
    return vehicles_[static_cast<std::size_t>(index)]->source->expected_frames();
  }

 private:
  struct TruthBody {
    std::string id;
    double lat_deg, lon_deg;
    bool dummy;
    fs::path file;  // the truth file that first named it
  };

  void info(const std::string& text) const {
    sar_event e{};
    e.kind = SAR_EVENT_INFO;
    plugin::write_message(e.text, sizeof e.text, text);
    sink_.emit(e);
  }

  void configure(const geo::Node& n) {
    n.only({"flights", "base_dir", "origin"});
    const fs::path base = n.string("base_dir", ".");
    const geo::Node o = n.object("origin");
    o.only({"lat", "lon", "alt_m"});
    frame_ = geo::LocalFrame({o.number("lat", -90, 90), o.number("lon", -180, 180), o.number("alt_m", -1000, 20000)});
    if (!n.has("flights")) throw InputError(n.at("flights") + ": missing (a recorded flight folder, or a list)");
    std::vector<nlohmann::json> entries;
    const auto& f = n.json()["flights"];
    if (f.is_array()) {
      entries.assign(f.begin(), f.end());
    } else {
      entries.push_back(f);
    }
    if (entries.empty()) throw InputError(n.at("flights") + ": no flight");
    for (std::size_t i = 0; i < entries.size(); ++i) read_entry(entries[i], n.at("flights[" + std::to_string(i) + "]"), base);
    std::map<std::string, int> ids;
    for (const auto& fl : flights_)
      if (++ids[fl.vehicle_id] > 1) throw InputError(n.at("flights") + ": two recordings of vehicle " + fl.vehicle_id);
  }

  void read_entry(const nlohmann::json& e, const std::string& at, const fs::path& base) {
    flight::ReadOptions options;
    fs::path path;
    if (e.is_string()) {
      path = e.get<std::string>();
    } else {
      const geo::Node x(e, at);
      x.only({"path", "vehicle", "telemetry", "time_offset_s", "max_telemetry_gap_s", "thermal_camera", "colour_camera",
              "palette", "mask", "altitude_datum", "geoid_offset_m", "ground_alt_m", "thermal_encoding"});
      path = x.string("path");
      auto file = [&](const std::string& key) {
        fs::path p = x.string(key);
        return p.is_relative() ? base / p : p;
      };
      options.vehicle_id = x.string("vehicle", "");
      if (x.has("telemetry")) options.telemetry = file("telemetry");
      if (x.has("time_offset_s")) options.time_offset_s = x.number("time_offset_s", -1e6, 1e6);
      if (x.has("max_telemetry_gap_s")) options.max_telemetry_gap_s = x.number("max_telemetry_gap_s", 1e-3, 3600);
      if (x.has("thermal_camera")) options.thermal_camera = file("thermal_camera");
      if (x.has("colour_camera")) options.colour_camera = file("colour_camera");
      options.palette = x.string("palette", "");
      if (x.has("mask")) {
        const std::string m = x.string("mask");
        options.mask = m == "auto" || m == "none" ? m : file("mask").string();
      }
      if (x.has("altitude_datum") || x.has("geoid_offset_m"))
        options.datum = geo::VerticalDatum{
            geo::vertical_datum_kind(x.string("altitude_datum", "ellipsoid"), x.at("altitude_datum")),
            x.number("geoid_offset_m", -200, 200, 0.0)};
      if (x.has("ground_alt_m")) options.ground_alt_m = x.number("ground_alt_m", -1000, 20000);
      if (x.has("thermal_encoding"))
        options.thermal_encoding = geo::enum_of<flight::ThermalEncoding>(
            {{flight::ThermalEncoding::gray8, "gray8"}, {flight::ThermalEncoding::gray16, "gray16"},
             {flight::ThermalEncoding::palette, "palette"}},
            x.string("thermal_encoding"), x.at("thermal_encoding"));
    }
    if (path.is_relative()) path = base / path;
    // A recording of several vehicles (as --record writes it) is each of its flights.
    const auto several = flight::flights_in(path);
    const std::vector<fs::path> paths = several.empty() ? std::vector<fs::path>{path} : several;
    for (const auto& p : paths) {
      flight::Flight fl = flight::read_flight(p, options);
      if (fl.truth) read_truth(*fl.truth);
      flights_.push_back(std::move(fl));
    }
  }

  // The flights of one recording each carry the mission's truth: a body is one body in all.
  void read_truth(const fs::path& file) {
    has_truth_ = true;
    for (const geo::PointFeature& p : geo::read_point_features(file)) {
      const auto same =
          std::find_if(truth_.begin(), truth_.end(), [&](const TruthBody& b) { return b.id == p.id; });
      if (same == truth_.end()) {
        truth_.push_back({p.id, p.lat_deg, p.lon_deg, p.kind == "dummy", file});
        continue;
      }
      // Two flights' truths that disagree on a body: whichever came first would silently win.
      const double apart_m = geo::LocalFrame({same->lat_deg, same->lon_deg, 0.0})
                                 .to_ned({p.lat_deg, p.lon_deg, 0.0})
                                 .head<2>()
                                 .norm();
      if (apart_m > kSameBody_m || same->dummy != (p.kind == "dummy"))
        throw InputError(file.string() + ": body '" + p.id.substr(0, 40) + "' is " +
                         geo::format_number(apart_m) + " m from (or another kind than) the same body in " +
                         same->file.string() + ": the flights of one recording share one truth");
    }
  }

  plugin::EventSink sink_;
  geo::LocalFrame frame_{geo::Geodetic{0, 0, 0}};
  std::vector<flight::Flight> flights_;
  std::vector<TruthBody> truth_;
  bool has_truth_ = false;  // a truth file of no bodies is a truth: every confirmed location is false
  std::vector<std::unique_ptr<Vehicle>> vehicles_;
};

const sar_plugin_descriptor kDescriptor = {SAR_PLUGIN_ABI_VERSION, sizeof(sar_plugin_descriptor), "replay",
                                           SAR_PLUGIN_PLATFORM, nullptr, plugin::platform_table<ReplayPlatform>()};

}  // namespace

SAR_PLUGIN_DEFINE_ENTRY(kDescriptor)
