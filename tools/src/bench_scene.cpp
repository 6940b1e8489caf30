#include <sar/tools/bench_scene.hpp>

#include <sar/sim/render.hpp>

#include <random>

namespace sar::tools {
namespace {

const geo::Geodetic kOrigin{55.7, 13.4, 60.0};
constexpr double kSpeed_mps = 10.0;  // flying north, as a scan leg does

sim::World bench_world(const std::vector<Eigen::Vector2d>& bodies_ne_m, const std::vector<double>& headings_deg,
                       unsigned seed) {
  const geo::LocalFrame frame(kOrigin);
  nlohmann::json bodies = nlohmann::json::array();
  for (std::size_t i = 0; i < bodies_ne_m.size(); ++i) {
    const geo::Geodetic g = frame.to_geodetic({bodies_ne_m[i].x(), bodies_ne_m[i].y(), 0.0});
    bodies.push_back({{"lat", g.lat_deg}, {"lon", g.lon_deg}, {"heading_deg", headings_deg[i]}, {"kind", "person"}});
  }
  return sim::parse_world({{"origin", {{"lat", kOrigin.lat_deg}, {"lon", kOrigin.lon_deg}, {"alt_m", kOrigin.alt_m}}},
                           {"seed", seed},
                           {"bodies", bodies}},
                          "bench world");
}

}  // namespace

BenchScene make_bench_scene(cv::Size thermal_px, cv::Size colour_px, double hfov_deg, double altitude_m, int bodies,
                            const std::vector<sim::PedestrianCrop>& walkers, unsigned seed) {
  geo::CameraMounting colour_mount;
  colour_mount.camera_offset_ptu_m = {0.0, 0.12, 0.0};
  BenchScene s{kOrigin,
               detection::CameraRig{
                   geo::Camera(geo::CameraIntrinsics::from_hfov(thermal_px.width, thermal_px.height,
                                                                geo::deg_to_rad(hfov_deg))),
                   {},
                   geo::Camera(geo::CameraIntrinsics::from_hfov(colour_px.width, colour_px.height,
                                                                geo::deg_to_rad(hfov_deg))),
                   colour_mount},
               {},
               {}};

  // Bodies on a jittered grid well inside both footprints, at random headings.
  const double half_e_m = 0.6 * altitude_m * std::tan(geo::deg_to_rad(hfov_deg / 2));
  const double half_n_m = half_e_m * thermal_px.height / thermal_px.width;
  std::mt19937 gen(seed);
  std::uniform_real_distribution<double> unit(-1.0, 1.0), heading_deg(0.0, 360.0);
  const int cols = std::max(1, static_cast<int>(std::ceil(std::sqrt(bodies * 1.4))));
  const int rows = std::max(1, (bodies + cols - 1) / cols);
  std::vector<double> headings_deg;
  for (int i = 0; i < bodies; ++i) {
    const double n = half_n_m * (rows == 1 ? 0.0 : -1.0 + 2.0 * (i / cols) / (rows - 1)) + 0.3 * unit(gen);
    const double e = half_e_m * (cols == 1 ? 0.0 : -1.0 + 2.0 * (i % cols) / (cols - 1)) + 0.3 * unit(gen);
    s.bodies_ne_m.emplace_back(n, e);
    headings_deg.push_back(heading_deg(gen));
  }
  const sim::World world = bench_world(s.bodies_ne_m, headings_deg, seed);
  const sim::Orthomosaic ortho(world, walkers);
  const sim::RenderProfile profile = sim::realistic_profile();
  sim::Renderer renderer(ortho, world, profile.render, seed);

  s.pair.vehicle.position_ned_m = {0, 0, -altitude_m};
  s.pair.ptu = {0, geo::deg_to_rad(-90)};
  auto pose_before = [&](double dt_s, const geo::CameraMounting& mount) {
    geo::VehiclePose v = s.pair.vehicle;
    v.position_ned_m.x() -= kSpeed_mps * dt_s;
    return geo::camera_pose(v, s.pair.ptu, mount);
  };
  const sim::Exposure thermal_exposure{pose_before(profile.thermal_smear_s, {})};
  const sim::Exposure colour_exposure{pose_before(profile.colour_exposure_s, colour_mount)};
  s.pair.thermal = renderer.thermal(s.rig.thermal, pose_before(0, {}), &thermal_exposure);
  s.pair.colour = renderer.colour(s.rig.colour, pose_before(0, colour_mount), &colour_exposure);
  return s;
}

}  // namespace sar::tools
