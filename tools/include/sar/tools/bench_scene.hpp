// Benchmark scenes: a thermal + colour frame pair of a simulated world seen from a nadir rig,
// rendered the way the simulated platform renders a flight (sim::Orthomosaic, sim::Renderer with
// the realistic profile: halo, thermal smear, shutter blur at 10 m/s), with bodies drawn from the
// walkers the simulator uses (sim::recognisable_walkers), so that the share of bodies classified
// measures the pipeline on bodies it should recognise.
#pragma once

#include <sar/detection/detector.hpp>
#include <sar/sim/pedestrians.hpp>

#include <vector>

namespace sar::tools {

struct BenchScene {
  geo::Geodetic origin;  ///< the world's origin: the detector's local frame
  detection::CameraRig rig;
  detection::FramePair pair;
  std::vector<Eigen::Vector2d> bodies_ne_m;  ///< true body centres (north, east)
};

/// @param walkers bodies' appearance (cycled; sim::recognisable_walkers); @param bodies how many,
/// on a jittered grid inside both footprints at random headings; @param seed layout and noise
[[nodiscard]] BenchScene make_bench_scene(cv::Size thermal_px, cv::Size colour_px, double hfov_deg,
                                          double altitude_m, int bodies,
                                          const std::vector<sim::PedestrianCrop>& walkers, unsigned seed);

}  // namespace sar::tools
