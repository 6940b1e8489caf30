// The sim_platform plugin: the simulated helicopters and their camera pairs (sim/). Each vehicle
// flies its route with RMAX-like kinematics; every frame is rendered from the cameras' TRUE pose
// and comes with the MEASURED state of the error model; injected sensor faults stand in for the
// failures a real platform has. Config keys: docs/plugins.md.
#include <sar/geo/json_node.hpp>
#include <sar/geo/numbers.hpp>
#include <sar/plugin_sdk.hpp>
#include <sar/sim/render.hpp>
#include <sar/sim/vehicle.hpp>

#include <deque>
#include <exception>
#include <thread>

#include <opencv2/core/utility.hpp>
#include <mutex>

namespace {

using namespace sar;

constexpr double kHomeOnGround_m = 5.0;    // a home farther off the world's ground is refused
constexpr double kRouteClearance_m = 2.0;  // the least height a route passes above the ground's posts
constexpr double kRouteMargin_m = 2.0;     // and sideways: posts this near the line count (drift, rotor)

enum class FaultKind { NanAttitude, GpsDropout, TimeBackwards, DropFrames, CorruptFrame };

struct Fault {
  FaultKind kind;
  std::string vehicle;  // empty: every vehicle
  double start_s = 0, duration_s = 0;
  double fraction = 0;  // drop_frames
  double jump_s = 1.0;  // time_backwards
  [[nodiscard]] bool active(const std::string& id, double t_s) const {
    return (vehicle.empty() || vehicle == id) && t_s >= start_s && t_s < start_s + duration_s;
  }
};

struct Vehicle {
  std::string id;
  std::unique_ptr<sim::SimVehicle> flight;
  std::unique_ptr<sim::ErrorProcess> errors;
  std::unique_ptr<sim::Renderer> renderer;
  std::optional<geo::Camera> thermal_cam, colour_cam;
  geo::CameraMounting thermal_mount, colour_mount;  // nominal
  std::size_t sensor_from = 0, sensor_to = 0;        // route indices: cameras record in (from, to]
  double frame_period_s = 0.04;
  double t_s = 0;
  std::int64_t frame_index = 0;
  std::deque<sim::TrueState> history;  // the last second of truth, for delayed readings
  cv::Mat thermal, colour;
  std::mt19937 fault_rng;
  bool ended = false;
};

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

sim::TrueState interpolate(const std::deque<sim::TrueState>& h, double t_s) {
  if (t_s <= h.front().t_s) return h.front();
  for (std::size_t i = 1; i < h.size(); ++i) {
    if (h[i].t_s < t_s) continue;
    const sim::TrueState &a = h[i - 1], &b = h[i];
    const double w = (t_s - a.t_s) / std::max(1e-9, b.t_s - a.t_s);
    sim::TrueState s = b;
    s.t_s = t_s;
    s.position_ned_m = a.position_ned_m + w * (b.position_ned_m - a.position_ned_m);
    // Attitude changes little in one step; the nearer sample is close enough for a reading.
    if (w < 0.5) {
      s.attitude = a.attitude;
      s.ptu = a.ptu;
    }
    return s;
  }
  return h.back();
}

class SimPlatform {
 public:
  SimPlatform(const std::string& config_text, plugin::EventSink sink) : sink_(sink) {
    // The executive runs one thread per vehicle; OpenCV's own thread pool on top of that
    // oversubscribes the cores (threads spinning in sched_yield, measured in the mission profile).
    cv::setNumThreads(1);
    try {
      const nlohmann::json doc = geo::parse_json(config_text, "sim_platform config");
      configure(geo::Node(doc, "sim_platform"));
    } catch (const InputError& e) {
      throw plugin::BadInput(e.what());
    }
  }

  int add_vehicle(const sar_platform_vehicle& in) {
    std::lock_guard lock(mutex_);
    auto v = std::make_unique<Vehicle>();
    v->id = in.id ? in.id : "";
    if (in.route_size < 2 || !in.route) throw plugin::BadInput("vehicle " + v->id + ": route needs two points");
    std::vector<sim::Waypoint> route;
    for (std::size_t i = 0; i < in.route_size; ++i)
      route.push_back({{in.route[i].north_m, in.route[i].east_m, in.route[i].down_m},
                       in.route[i].speed_mps,
                       in.route[i].hold_s});
    // The helicopter takes off from the ground the detector assumes (flat at its home, docs/planning.md):
    // a home inside a hill or in the air would be flown, and its bodies silently missed.
    const Eigen::Vector3d home_ned_m(in.home_north_m, in.home_east_m, in.home_down_m);
    if (!home_ned_m.allFinite()) throw plugin::BadInput("vehicle " + v->id + ": home not finite");
    const double home_above_ground_m = -home_ned_m.z() - world_.ground_up_m(home_ned_m.x(), home_ned_m.y());
    if (std::isnan(home_above_ground_m))
      throw plugin::BadInput("vehicle " + v->id +
                             ": its home lies outside the world's terrain, where the ground is "
                             "not known: extend the terrain or move the home");
    if (std::abs(home_above_ground_m) > kHomeOnGround_m)
      throw plugin::BadInput(
          "vehicle " + v->id + ": its home is " + geo::format_number(std::abs(home_above_ground_m)) + " m " +
          (home_above_ground_m > 0 ? "above" : "below") +
          " the world's ground there: home.alt_m must be the ground's height under the home");
    // The route must stay above the world's ground (a world whose hills rise above the flight
    // height would be flown through): every post the legs cross or pass within 2 m of, with 2 m to
    // spare.
    for (std::size_t i = 0; i + 1 < route.size(); ++i) {
      const Eigen::Vector3d a = route[i].position_ned_m, b = route[i + 1].position_ned_m;
      if (!a.allFinite() || !b.allFinite()) throw plugin::BadInput("vehicle " + v->id + ": route point not finite");
      const geo::Clearance c = world_.clearance_over_ground(a, b, kRouteMargin_m);
      if (!(c.clearance_m >= kRouteClearance_m))  // NaN is refused too
        throw plugin::BadInput(
            "vehicle " + v->id + ": its route passes " +
            (c.clearance_m < 0 ? geo::format_number(-c.clearance_m) + " m below"
                               : "only " + geo::format_number(c.clearance_m) + " m above") +
            " the world's ground at north " + geo::format_number(c.post_ne_m.x()) + " m, east " +
            geo::format_number(c.post_ne_m.y()) + " m (" + geo::format_number(kRouteClearance_m) +
            " m needed within " + geo::format_number(kRouteMargin_m) +
            " m of the route): fly higher (altitude_m) or move the home");
    }
    // The simulated rotor holds any track in any wind (the wind only tilts it): beyond the vehicle's
    // top speed a real one could not even hold its position, and the run would read as a search.
    if (world_.wind.speed_mps > in.max_speed_mps)
      throw plugin::BadInput(
          "vehicle " + v->id + ": the world's wind (" + geo::format_number(world_.wind.speed_mps) +
          " m/s) is beyond its max_speed_mps (" + geo::format_number(in.max_speed_mps) +
          " m/s): it could not hold its track; give it a faster vehicle or the world less wind");
    sim::VehicleLimits limits;
    limits.max_speed_mps = in.max_speed_mps;
    limits.max_accel_mps2 = in.max_accel_mps2;
    limits.max_yaw_rate_dps = in.max_yaw_rate_dps;
    limits.climb_rate_mps = in.climb_rate_mps;
    const std::uint32_t seed = seed_ * 1000003u + static_cast<std::uint32_t>(vehicles_.size()) * 7919u;
    v->flight = std::make_unique<sim::SimVehicle>(Eigen::Vector3d(in.home_north_m, in.home_east_m, in.home_down_m),
                                                 route, limits, world_.wind, seed);
    v->errors = std::make_unique<sim::ErrorProcess>(world_.errors, seed + 1);
    v->renderer = std::make_unique<sim::Renderer>(*ortho_, world_, render_, seed + 2);
    v->thermal_cam = geo::Camera::load_yaml(in.thermal_camera_yaml);
    v->colour_cam = geo::Camera::load_yaml(in.colour_camera_yaml);
    v->colour_mount.camera_offset_ptu_m = {in.colour_offset_m[0], in.colour_offset_m[1], in.colour_offset_m[2]};
    if (in.record_after_index < 0 || in.record_until_index < in.record_after_index)
      throw plugin::BadInput("vehicle " + v->id + ": record_after_index / record_until_index out of order");
    v->sensor_from = static_cast<std::size_t>(in.record_after_index);
    v->sensor_to = static_cast<std::size_t>(in.record_until_index);
    if (!(in.frame_rate_hz > 0 && in.frame_rate_hz <= 200)) throw plugin::BadInput("frame_rate_hz: outside (0, 200]");
    v->frame_period_s = 1.0 / in.frame_rate_hz;
    v->fault_rng.seed(seed + 3);
    v->history.push_back(v->flight->state());
    vehicles_.push_back(std::move(v));
    return static_cast<int>(vehicles_.size()) - 1;
  }

  sar_status next_frame(int index, sar_frame& out) {
    if (index < 0 || index >= static_cast<int>(vehicles_.size()))
      throw plugin::BadInput("no vehicle " + std::to_string(index));
    Vehicle& v = *vehicles_[static_cast<std::size_t>(index)];
    if (v.ended) return SAR_END;
    // Advance the truth one frame period in small steps, keeping a second of history.
    const int substeps = std::max(1, static_cast<int>(std::ceil(v.frame_period_s / 0.02)));
    for (int k = 0; k < substeps; ++k) {
      v.flight->step(v.frame_period_s / substeps);
      v.history.push_back(v.flight->state());
    }
    while (v.history.size() > 2 && v.history.back().t_s - v.history.front().t_s > 1.0) v.history.pop_front();
    v.t_s = v.flight->state().t_s;
    if (v.flight->landed()) {
      v.ended = true;
      return SAR_END;
    }
    out = sar_frame{};
    out.frame_index = v.frame_index++;
    const sim::MeasuredState m = v.errors->measure(v.t_s, [&](double t) { return interpolate(v.history, t); });
    sar_vehicle_state& s = out.state;
    s.t_s = m.t_s;
    s.north_m = m.position_ned_m.x();
    s.east_m = m.position_ned_m.y();
    s.down_m = m.position_ned_m.z();
    s.roll_rad = m.attitude.roll_rad;
    s.pitch_rad = m.attitude.pitch_rad;
    s.yaw_rad = m.attitude.yaw_rad;
    s.pan_rad = m.ptu.pan_rad;
    s.tilt_rad = m.ptu.tilt_rad;
    const std::size_t target = v.flight->target();
    s.route_index = static_cast<int32_t>(target);
    s.airborne = 1;

    const bool recording = target > v.sensor_from && target <= v.sensor_to;
    bool corrupt = false;
    for (const Fault& f : faults_) {
      if (!f.active(v.id, v.t_s)) continue;
      switch (f.kind) {
        case FaultKind::NanAttitude: s.roll_rad = s.pitch_rad = s.yaw_rad = std::nan(""); break;
        case FaultKind::GpsDropout: s.north_m = s.east_m = s.down_m = std::nan(""); break;
        case FaultKind::TimeBackwards: s.t_s -= f.jump_s; break;
        case FaultKind::DropFrames:
          if (std::uniform_real_distribution<double>(0, 1)(v.fault_rng) < f.fraction) return SAR_NO_FRAME;
          break;
        case FaultKind::CorruptFrame: corrupt = true; break;
      }
    }
    if (!recording) return SAR_OK;  // state only: the cameras record from S to E

    // Render from the TRUE camera poses: the true state now, the true mounts, the vibration.
    const sim::TrueState& truth = v.flight->state();
    auto true_pose = [&](const geo::CameraMounting& nominal, double t_s) {
      const sim::TrueState s_t = t_s >= v.t_s ? truth : interpolate(v.history, t_s);
      geo::CameraMounting mount = v.errors->true_mounting(nominal);
      mount.rotation_ptu_from_camera = v.errors->vibration(t_s) * mount.rotation_ptu_from_camera;
      return geo::camera_pose({s_t.position_ned_m, s_t.attitude}, s_t.ptu, mount);
    };
    // Each image smears over its exposure: the microbolometer's time constant, the shutter time.
    const sim::Exposure thermal_exposure{true_pose(v.thermal_mount, v.t_s - thermal_smear_s_)};
    const sim::Exposure colour_exposure{true_pose(v.colour_mount, v.t_s - colour_exposure_s_)};
    v.thermal = v.renderer->thermal(*v.thermal_cam, true_pose(v.thermal_mount, v.t_s),
                                    thermal_smear_s_ > 0 ? &thermal_exposure : nullptr);
    v.colour = v.renderer->colour(*v.colour_cam, true_pose(v.colour_mount, v.t_s),
                                  colour_exposure_s_ > 0 ? &colour_exposure : nullptr);
    out.thermal = view_of(v.thermal);
    out.colour = view_of(v.colour);
    if (corrupt) out.thermal.height_px /= 2;  // a truncated frame, as a broken capture delivers
    return SAR_OK;
  }

  std::optional<std::size_t> truth(sar_truth_body* out, std::size_t capacity) const {
    const geo::LocalFrame frame(world_.origin);
    std::size_t n = 0;
    for (const auto& b : world_.bodies) {
      if (n < capacity) {
        sar_truth_body& t = out[n];
        t = sar_truth_body{};
        plugin::write_message(t.id, sizeof t.id, b.id);
        t.north_m = b.position_ne_m.x();
        t.east_m = b.position_ne_m.y();
        const geo::Geodetic g = frame.to_geodetic({t.north_m, t.east_m, -world_.ground_up_m(t.north_m, t.east_m)});
        t.lat_deg = g.lat_deg;
        t.lon_deg = g.lon_deg;
        t.dummy = b.kind == sim::BodyKind::Dummy ? 1 : 0;
      }
      ++n;
    }
    return n;
  }

  void true_position(int index, double p[3]) const {
    if (index < 0 || index >= static_cast<int>(vehicles_.size())) throw plugin::BadInput("no such vehicle");
    const Eigen::Vector3d& x = vehicles_[static_cast<std::size_t>(index)]->flight->state().position_ned_m;
    p[0] = x.x();
    p[1] = x.y();
    p[2] = x.z();
  }

 private:
  void configure(const geo::Node& n) {
    n.only({"world", "seed", "thermal_encoding", "render", "faults", "base_dir", "cascade_dir", "origin"});
    std::filesystem::path world_file = n.string("world");
    if (world_file.is_relative()) world_file = std::filesystem::path(n.string("base_dir", ".")) / world_file;
    require_regular_file(world_file, n.at("world") + ": ");
    world_ = sim::read_world(world_file);
    if (n.has("origin")) {
      // Every state this platform reports is in the world's local frame; the mission's must be it.
      const geo::Node o = n.object("origin");
      o.only({"lat", "lon", "alt_m"});
      const geo::Geodetic mission{o.number("lat", -90, 90), o.number("lon", -180, 180), o.number("alt_m", -1000, 20000)};
      const Eigen::Vector3d off = geo::LocalFrame(world_.origin).to_ned(mission);
      if (off.norm() > 0.01)
        throw InputError(n.at("origin") + ": the mission's origin is " + std::to_string(off.norm()) + " m from the world's (" +
                         world_file.string() + "); give both the same origin");
    }
    seed_ = static_cast<std::uint32_t>(n.integer("seed", 0, 4294967295L, world_.seed));
    world_.seed = seed_;
    render_.radiometric = geo::enum_of<bool>({{false, "gray8"}, {true, "radiometric16"}},
                                             n.string("thermal_encoding", "gray8"), n.at("thermal_encoding"));
    if (n.has("render")) {
      const geo::Node r = n.object("render");
      r.only({"profile", "colour_noise_sd", "thermal_noise_sd_c", "optics_blur_px", "agc_clip_fraction", "halo_gain",
              "halo_sigma_px", "thermal_smear_s", "colour_exposure_s", "thermal_detector_scale"});
      if (!geo::enum_of<bool>({{true, "realistic"}, {false, "clean"}}, r.string("profile", "realistic"), r.at("profile")))
        render_.halo_gain = thermal_smear_s_ = colour_exposure_s_ = 0.0;
      render_.thermal_detector_scale =
          r.number("thermal_detector_scale", 0.1, 1, render_.thermal_detector_scale);
      render_.halo_gain = r.number("halo_gain", 0, 2, render_.halo_gain);
      render_.halo_sigma_px = r.number("halo_sigma_px", 0, 50, render_.halo_sigma_px);
      thermal_smear_s_ = r.number("thermal_smear_s", 0, 0.1, thermal_smear_s_);
      colour_exposure_s_ = r.number("colour_exposure_s", 0, 0.1, colour_exposure_s_);
      render_.agc_clip_fraction = r.number("agc_clip_fraction", 0, 0.2, render_.agc_clip_fraction);
      render_.colour_noise_sd = r.number("colour_noise_sd", 0, 50, render_.colour_noise_sd);
      render_.thermal_noise_sd_c = r.number("thermal_noise_sd_c", 0, 10, render_.thermal_noise_sd_c);
      render_.optics_blur_px = r.number("optics_blur_px", 0, 10, render_.optics_blur_px);
    }
    const auto& faults = n.array("faults");
    for (std::size_t i = 0; i < faults.size(); ++i) {
      const geo::Node f(faults[i], n.at("faults[" + std::to_string(i) + "]"));
      f.only({"kind", "vehicle", "start_s", "duration_s", "fraction", "jump_s"});
      Fault x{};
      x.kind = geo::enum_of<FaultKind>({{FaultKind::NanAttitude, "nan_attitude"},
                                        {FaultKind::GpsDropout, "gps_dropout"},
                                        {FaultKind::TimeBackwards, "time_backwards"},
                                        {FaultKind::DropFrames, "drop_frames"},
                                        {FaultKind::CorruptFrame, "corrupt_frame"}},
                                       f.string("kind"), f.at("kind"));
      x.vehicle = f.string("vehicle", "");
      x.start_s = f.number("start_s", 0, 1e6, 0.0);
      x.duration_s = f.number("duration_s", 0, 1e6, 1e6);
      x.fraction = f.number("fraction", 0, 1, 0.0);
      x.jump_s = f.number("jump_s", 0, 1e6, 1.0);
      faults_.push_back(x);
    }
    const auto video = sim::vtest_avi();
    if (!video) throw InputError("sim_platform: vtest.avi not found (Debian opencv-doc; run scripts/setup)");
    // The cascades only choose which walkers serve as bodies (sim/pedestrians.hpp says why). The
    // walkers are found while the ground is painted: each takes seconds.
    const char* env = std::getenv("SAR_CASCADE_DIR");
    const std::string cascades = n.string("cascade_dir", env && *env ? env : "/usr/share/opencv4/haarcascades");
    std::exception_ptr walker_error;
    std::thread walkers([&] {
      try {
        crops_ = sim::recognisable_walkers(*video, cascades);
      } catch (...) {
        walker_error = std::current_exception();
      }
    });
    try {
      ortho_ = std::make_unique<sim::Orthomosaic>(world_);
    } catch (...) {
      walkers.join();
      throw;
    }
    walkers.join();
    if (walker_error) std::rethrow_exception(walker_error);
    if (crops_.empty()) throw InputError("sim_platform: no usable walkers in " + video->string());
    ortho_->paint_bodies(world_, crops_);
    if (ortho_->resolution_m() > sim::OrthoConfig{}.resolution_m * 1.001) {
      sar_event e{};
      e.kind = SAR_EVENT_INFO;
      plugin::write_message(e.text, sizeof e.text,
                            "sim_platform: the world is painted at " +
                                geo::format_number(ortho_->resolution_m()) +
                                " m a pixel, coarser than 5 cm, to stay within " +
                                geo::format_number(sim::OrthoConfig{}.pixel_budget / 1e6) + " Mpx");
      sink_.emit(e);
    }
  }

  plugin::EventSink sink_;
  sim::World world_;
  std::uint32_t seed_ = 1;
  // The realistic profile by default: a camera's edge-enhancement halo, a microbolometer's time
  // constant and a 1/250 s shutter; render.profile "clean" turns all three off (docs/plugins.md).
  sim::RenderConfig render_ = sim::realistic_profile().render;
  double thermal_smear_s_ = sim::realistic_profile().thermal_smear_s;
  double colour_exposure_s_ = sim::realistic_profile().colour_exposure_s;
  std::vector<Fault> faults_;
  std::vector<sim::PedestrianCrop> crops_;
  std::unique_ptr<sim::Orthomosaic> ortho_;
  std::vector<std::unique_ptr<Vehicle>> vehicles_;
  std::mutex mutex_;
};

}  // namespace

namespace {
const sar_plugin_descriptor kDescriptor = {SAR_PLUGIN_ABI_VERSION, sizeof(sar_plugin_descriptor), "sim_platform",
                                           SAR_PLUGIN_PLATFORM, nullptr, plugin::platform_table<SimPlatform>()};
}  // namespace

SAR_PLUGIN_DEFINE_ENTRY(kDescriptor)
