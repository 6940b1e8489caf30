// The simulated helicopter: flies its route within its limits, takes off and lands, tilts into
// its acceleration and the wind; the same seed flies the same flight.
#include <gtest/gtest.h>

#include <sar/sim/vehicle.hpp>

using namespace sar;

namespace {

std::vector<sim::Waypoint> square() {
  return {{{0, 0, -50}, 5},
          {{200, 0, -50}, 10},
          {{200, 100, -50}, 3},
          {{0, 100, -50}, 10, 5.0},
          {{0, 0, -50}, 10}};
}

sim::Wind calm() { return {0.0, 0.0, 0.0}; }

}  // namespace

TEST(SimVehicle, FliesTheRouteWithinItsLimitsAndLands) {
  const sim::VehicleLimits limits;
  sim::SimVehicle v({0, 0, 0}, square(), limits, calm(), 1);
  const double dt = 0.02;
  double max_speed = 0, max_accel = 0, max_yaw_rate = 0, max_alt = 0;
  Eigen::Vector3d last_v = Eigen::Vector3d::Zero();
  double last_yaw = v.state().attitude.yaw_rad;
  std::vector<bool> passed(square().size(), false);
  int steps = 0;
  while (!v.landed() && steps++ < 200000) {
    v.step(dt);
    const Eigen::Vector3d vel = v.velocity_ned_mps();
    max_speed = std::max(max_speed, vel.head<2>().norm());
    max_accel = std::max(max_accel, (vel - last_v).head<2>().norm() / dt);
    double dyaw = std::abs(v.state().attitude.yaw_rad - last_yaw);
    dyaw = std::min(dyaw, 2 * M_PI - dyaw);
    max_yaw_rate = std::max(max_yaw_rate, dyaw / dt);
    max_alt = std::max(max_alt, -v.state().position_ned_m.z());
    for (std::size_t i = 0; i < passed.size(); ++i)
      if ((v.state().position_ned_m - square()[i].position_ned_m).norm() < 1.0) passed[i] = true;
    last_v = vel;
    last_yaw = v.state().attitude.yaw_rad;
  }
  ASSERT_TRUE(v.landed());
  for (std::size_t i = 0; i < passed.size(); ++i) EXPECT_TRUE(passed[i]) << "waypoint " << i;
  EXPECT_LE(max_speed, limits.max_speed_mps + 1e-9);
  EXPECT_GT(max_speed, 9.0);  // the long legs reach their speed
  EXPECT_LE(max_accel, limits.max_accel_mps2 + 1e-6);
  EXPECT_LE(max_yaw_rate, limits.max_yaw_rate_dps * M_PI / 180 + 1e-6);
  EXPECT_NEAR(max_alt, 50.0, 1e-6);
  EXPECT_NEAR(v.state().position_ned_m.z(), 0.0, 1e-9);
  // 600 m at up to 10 m/s, stops at the corners, a 5 s hover, 25 s up and 25 s down.
  EXPECT_GT(v.state().t_s, 600.0 / 10 + 5 + 50);
  EXPECT_LT(v.state().t_s, 400.0);
}

TEST(SimVehicle, TiltsIntoTheWindAndItsAcceleration) {
  sim::VehicleLimits limits;
  // Hovering in a 5 m/s wind from the west: the vehicle leans west (into the wind).
  sim::SimVehicle hover({0, 0, 0}, {{{0, 0, -30}, 5, 1000.0}, {{0, 0, -30}, 5}}, limits, {5.0, 270.0, 0.0},
                        2);
  for (int k = 0; k < 2000; ++k) hover.step(0.02);
  const Eigen::Matrix3d r = geo::rotation_ned_from_body(hover.state().attitude);
  const Eigen::Vector3d thrust_ned = r * Eigen::Vector3d(0, 0, -1);  // up along the rotor axis
  EXPECT_LT(thrust_ned.y(), 0.0);                                    // towards the west
  EXPECT_NEAR(std::atan2(-thrust_ned.y(), -thrust_ned.z()), std::atan2(limits.drag_per_s * 5.0, 9.80665),
              1e-3);
  // Cruising north in calm air: nose down by the drag tilt.
  sim::SimVehicle cruise({0, 0, 0}, {{{0, 0, -30}, 10}, {{2000, 0, -30}, 10}}, limits, calm(), 3);
  for (int k = 0; k < 3000; ++k) cruise.step(0.02);
  EXPECT_NEAR(cruise.velocity_ned_mps().x(), 10.0, 1e-6);
  EXPECT_NEAR(cruise.state().attitude.pitch_rad, -std::atan2(limits.drag_per_s * 10.0, 9.80665), 1e-6);
}

TEST(SimVehicle, SameSeedSameFlight) {
  const sim::Wind gusty{4.0, 200.0, 1.5};
  sim::SimVehicle a({0, 0, 0}, square(), {}, gusty, 9), b({0, 0, 0}, square(), {}, gusty, 9),
      c({0, 0, 0}, square(), {}, gusty, 10);
  for (int k = 0; k < 2000; ++k) {  // 80 s: in the air
    a.step(0.04);
    b.step(0.04);
    c.step(0.04);
  }
  EXPECT_EQ(a.state().attitude.roll_rad, b.state().attitude.roll_rad);
  EXPECT_NE(a.state().attitude.roll_rad, c.state().attitude.roll_rad);
}
