// `sar geo locate`: where on the ground a pixel of a posed camera looks, as JSON.
#include <sar/executive/commands.hpp>
#include <sar/flight/dji.hpp>
#include <sar/geo/camera.hpp>
#include <sar/geo/dem.hpp>
#include <sar/geo/error.hpp>
#include <sar/geo/geodesy.hpp>
#include <sar/geo/numbers.hpp>
#include <sar/geo/projection.hpp>

#include <nlohmann/json.hpp>

#include <iostream>
#include <memory>
#include <optional>
#include <sstream>

namespace sar::executive {
namespace {

struct LocateOptions {
  std::string camera_file, image;
  std::optional<double> lat_deg, lon_deg, alt_m;
  std::optional<double> roll_deg, pitch_deg, yaw_deg;
  double pan_deg = 0, tilt_deg = 0;
  std::optional<double> gimbal_roll_deg, gimbal_pitch_deg, gimbal_yaw_deg;
  std::string pixel;
  std::optional<double> ground_alt_m;
  std::string dem;
};

double need(const std::optional<double>& v, const char* flag) {
  if (!v) throw InputError(std::string(flag) + ": required (or give --image)");
  return *v;
}

Eigen::Vector2d parse_pixel(const std::string& text) {
  std::istringstream in(text);
  double u = 0, v = 0;
  char comma = 0;
  if (!(in >> u >> comma >> v) || comma != ',' || !(in >> std::ws).eof() || !std::isfinite(u) || !std::isfinite(v))
    throw InputError("--pixel: expected 'u,v' (two numbers), got '" + text + "'");
  return {u, v};
}

int run_locate(const LocateOptions& o) {
  using namespace sar::geo;
  // The pose: typed in, or read from a still's XMP (a DJI still: the gimbal in the world frame).
  std::optional<flight::DjiStill> still;
  if (!o.image.empty()) {
    std::error_code ec;
    if (!std::filesystem::is_regular_file(o.image, ec)) throw InputError("--image " + o.image + ": not a file");
    still = flight::read_dji_still(o.image);
  }
  std::optional<Camera> camera;
  std::string intrinsics = "calibration " + o.camera_file;
  if (!o.camera_file.empty()) {
    camera = Camera::load_yaml(o.camera_file);
  } else if (still) {
    const flight::ExifCamera e = flight::camera_from_exif(*still);
    camera = e.camera;
    intrinsics = e.how;
  } else {
    throw InputError("--camera: required (or give --image, whose EXIF gives the intrinsics)");
  }
  const Geodetic vehicle = still ? Geodetic{still->lat_deg, still->lon_deg, still->absolute_alt_m}
                                 : Geodetic{need(o.lat_deg, "--lat"), need(o.lon_deg, "--lon"), need(o.alt_m, "--alt")};
  validate_geodetic(vehicle, "vehicle (--lat/--lon/--alt)");
  // Flat ground: --ground-alt, else a still's take-off point (AbsoluteAltitude - RelativeAltitude).
  const double ground_alt_m =
      o.ground_alt_m ? *o.ground_alt_m : still ? still->absolute_alt_m - still->relative_alt_m : 0.0;
  // The local frame sits on the ground below the vehicle so that the ground is the level plane
  // down = 0 (the curvature over a few hundred metres is millimetres).
  const LocalFrame frame({vehicle.lat_deg, vehicle.lon_deg, ground_alt_m});
  VehiclePose pose;
  pose.position_ned_m = frame.to_ned(vehicle);
  pose.attitude = still ? still->flight
                        : Attitude{deg_to_rad(o.roll_deg.value_or(0)), deg_to_rad(o.pitch_deg.value_or(0)),
                                   deg_to_rad(o.yaw_deg.value_or(0))};
  validate_attitude(pose.attitude, "attitude (--roll/--pitch/--yaw)");
  CameraPose camera_at;
  if (still || o.gimbal_pitch_deg) {
    const GimbalAttitude g = still ? still->gimbal
                                   : GimbalAttitude{deg_to_rad(o.gimbal_roll_deg.value_or(0)), deg_to_rad(*o.gimbal_pitch_deg),
                                                    deg_to_rad(o.gimbal_yaw_deg.value_or(0))};
    validate_gimbal(g, "gimbal (--gimbal-roll/--gimbal-pitch/--gimbal-yaw)");
    camera_at = camera_pose_from_gimbal(pose, g, CameraMounting{});
  } else {
    if (!o.roll_deg || !o.pitch_deg || !o.yaw_deg)
      throw InputError("--roll, --pitch, --yaw: required with PTU angles (or give --gimbal-pitch, or --image)");
    const PtuAngles ptu{deg_to_rad(o.pan_deg), deg_to_rad(o.tilt_deg)};
    validate_ptu(ptu, "ptu (--pan/--tilt)");
    camera_at = camera_pose(pose, ptu, CameraMounting{});
  }
  const Eigen::Vector2d pixel = o.pixel.empty() ? Eigen::Vector2d(0.5 * (camera->width_px() - 1), 0.5 * (camera->height_px() - 1))
                                                : parse_pixel(o.pixel);
  if (!camera->in_image(pixel)) throw InputError("--pixel: " + o.pixel + " lies outside the image");

  std::optional<TerrainGrid> dem;
  if (!o.dem.empty()) dem.emplace(load_dem(o.dem, frame, {}));
  if (!dem && camera_at.position_ned_m.z() >= 0.0)
    throw InputError("--ground-alt: the ground (" + geo::format_number(ground_alt_m) +
                     " m) is not below the camera (" + geo::format_number(vehicle.alt_m) + " m)");
  const GroundHit hit = dem ? locate_on_terrain(*camera, camera_at, pixel, *dem)
                            : locate_on_plane(*camera, camera_at, pixel, Plane::level(0.0));
  if (!hit) throw InputError("--pixel " + o.pixel + ": " + hit.reason);
  const Geodetic ground = frame.to_geodetic(hit.point_ned_m);
  const auto sampling = ground_sampling(*camera, camera_at, pixel, Plane::level(hit.point_ned_m.z()));

  nlohmann::json out;
  out["pixel"] = {pixel.x(), pixel.y()};
  out["lat_deg"] = ground.lat_deg;
  out["lon_deg"] = ground.lon_deg;
  out["alt_m"] = ground.alt_m;
  out["north_of_vehicle_m"] = hit.point_ned_m.x() - pose.position_ned_m.x();
  out["east_of_vehicle_m"] = hit.point_ned_m.y() - pose.position_ned_m.y();
  out["range_m"] = hit.range_m;
  out["ground"] = dem ? "dem " + o.dem : "level at " + geo::format_number(ground_alt_m) + " m";
  out["intrinsics"] = intrinsics;
  if (sampling) out["gsd_m_per_px"] = sampling->mean_m_per_px();
  if (still && std::isfinite(still->lrf_lat_deg)) {
    // The camera's own laser rangefinder: how far from its target the answer lies.
    out["laser_target"] = {{"lat_deg", still->lrf_lat_deg}, {"lon_deg", still->lrf_lon_deg},
                           {"alt_m", still->lrf_abs_alt_m}, {"distance_m", still->lrf_distance_m}};
    out["from_laser_target_m"] = geodesic_inverse(ground, {still->lrf_lat_deg, still->lrf_lon_deg, 0}).distance_m;
  }
  std::cout << out.dump(2) << "\n";
  return 0;
}

}  // namespace

void add_geo_commands(CLI::App& app, Action& action) {
  CLI::App* geo = app.add_subcommand("geo", "Geometry tools");
  geo->require_subcommand(1);
  auto o = std::make_shared<LocateOptions>();
  CLI::App* locate = geo->add_subcommand("locate", "Geolocate a pixel on the level ground below a posed camera");
  locate->add_option("--image", o->image, "a DJI still: the pose from its XMP, the intrinsics from EXIF (unless --camera)");
  locate->add_option("--camera", o->camera_file, "OpenCV calibration YAML");
  locate->add_option("--lat", o->lat_deg, "camera latitude, degrees")->check(finite_number());
  locate->add_option("--lon", o->lon_deg, "camera longitude, degrees")->check(finite_number());
  locate->add_option("--alt", o->alt_m, "camera height above the WGS84 ellipsoid, metres")->check(finite_number());
  locate->add_option("--roll", o->roll_deg, "vehicle roll, degrees (NED, ZYX)")->check(finite_number());
  locate->add_option("--pitch", o->pitch_deg, "vehicle pitch, degrees")->check(finite_number());
  locate->add_option("--yaw", o->yaw_deg, "vehicle yaw, degrees clockwise from north")->check(finite_number());
  locate->add_option("--pan", o->pan_deg, "PTU pan, degrees (positive right)")->check(finite_number());
  locate->add_option("--tilt", o->tilt_deg, "PTU tilt, degrees (-90 = straight down)")->check(finite_number());
  locate->add_option("--gimbal-roll", o->gimbal_roll_deg, "world-frame gimbal roll, degrees (instead of PTU angles)")->check(finite_number());
  locate->add_option("--gimbal-pitch", o->gimbal_pitch_deg, "world-frame gimbal pitch, degrees (-90 = straight down)")->check(finite_number());
  locate->add_option("--gimbal-yaw", o->gimbal_yaw_deg, "world-frame gimbal yaw: the view's heading, degrees")->check(finite_number());
  locate->add_option("--pixel", o->pixel, "pixel 'u,v' (OpenCV: (0,0) = centre of the top-left pixel; default the centre)");
  locate->add_option("--ground-alt", o->ground_alt_m,
                     "ground height above the ellipsoid, metres (default 0, or the still's take-off point)")->check(finite_number());
  locate->add_option("--dem", o->dem, "a GeoTIFF DEM/DSM (heights above the ellipsoid) instead of level ground");
  // A pose typed in beside a still's would be ignored, and so would PTU angles beside a gimbal's.
  for (const char* typed : {"--lat", "--lon", "--alt", "--roll", "--pitch", "--yaw", "--pan", "--tilt",
                            "--gimbal-roll", "--gimbal-pitch", "--gimbal-yaw"})
    locate->get_option("--image")->excludes(locate->get_option(typed));
  for (const char* ptu : {"--pan", "--tilt"})
    for (const char* gimbal : {"--gimbal-roll", "--gimbal-pitch", "--gimbal-yaw"})
      locate->get_option(ptu)->excludes(locate->get_option(gimbal));
  locate->get_option("--dem")->excludes(locate->get_option("--ground-alt"));
  locate->callback([&action, o] { action = [o] { return run_locate(*o); }; });
}

}  // namespace sar::executive
