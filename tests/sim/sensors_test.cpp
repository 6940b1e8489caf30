// The error model's statistics match its configuration; no errors -> the truth; seeds repeat.
#include <gtest/gtest.h>

#include <sar/sim/sensors.hpp>

#include <cmath>
#include <numeric>

using namespace sar;

namespace {

sim::TrueState still(double t) {
  sim::TrueState s;
  s.t_s = t;
  s.position_ned_m = {100.0, 200.0, -50.0};
  s.attitude.yaw_rad = 0.5;
  s.ptu = {0.0, -M_PI / 2};
  return s;
}

// Moving north at 10 m/s, turning: shows the time offsets.
sim::TrueState moving(double t) {
  sim::TrueState s = still(t);
  s.position_ned_m.x() += 10.0 * t;
  s.attitude.yaw_rad = 0.1 * t;
  return s;
}

double sd(const std::vector<double>& v) {
  const double mean = std::accumulate(v.begin(), v.end(), 0.0) / v.size();
  double ss = 0;
  for (double x : v) ss += (x - mean) * (x - mean);
  return std::sqrt(ss / (v.size() - 1));
}

}  // namespace

TEST(ErrorModel, NoErrorsMeansTheTruth) {
  sim::ErrorProcess p(sim::ErrorModel::none(), 7);
  for (double t = 0; t < 10; t += 0.04) {
    const sim::MeasuredState m = p.measure(t, moving);
    EXPECT_NEAR((m.position_ned_m - moving(t).position_ned_m).norm(), 0.0, 1e-12);
    EXPECT_DOUBLE_EQ(m.attitude.yaw_rad, moving(t).attitude.yaw_rad);
    EXPECT_DOUBLE_EQ(m.ptu.tilt_rad, -M_PI / 2);
  }
  EXPECT_TRUE(p.vibration(1.234).isApprox(Eigen::Matrix3d::Identity()));
  geo::CameraMounting nominal;
  EXPECT_TRUE(p.true_mounting(nominal).rotation_ptu_from_camera.isApprox(Eigen::Matrix3d::Identity()));
}

TEST(ErrorModel, NoiseAndBiasSpreadsMatchTheConfiguration) {
  sim::ErrorModel m = sim::ErrorModel::none();
  m.gps_noise_sd_m = 0.3;
  m.attitude_noise_sd_deg = 0.5;
  m.ptu_noise_sd_deg = 0.2;
  m.gps_bias_sd_m = 2.0;
  m.gps_bias_tau_s = 100.0;
  // White noise within one flight (the bias barely moves over 4 s against tau = 100 s: removed by
  // differencing consecutive fixes, whose spread is sqrt(2) x the noise).
  sim::ErrorProcess p(m, 1);
  std::vector<double> dn, roll, tilt;
  Eigen::Vector3d last = p.measure(0.0, still).position_ned_m;
  for (int k = 1; k <= 4000; ++k) {
    const sim::MeasuredState s = p.measure(k * 0.001, still);
    dn.push_back((s.position_ned_m - last).x());
    last = s.position_ned_m;
    roll.push_back(s.attitude.roll_rad);
    tilt.push_back(s.ptu.tilt_rad);
  }
  EXPECT_NEAR(sd(dn) / std::sqrt(2.0), 0.3, 0.03);
  EXPECT_NEAR(sd(roll), geo::deg_to_rad(0.5), geo::deg_to_rad(0.05));
  EXPECT_NEAR(sd(tilt), geo::deg_to_rad(0.2), geo::deg_to_rad(0.02));
  // The bias across flights: its spread is the configured one, at the start and later.
  std::vector<double> b0, b1, product;
  for (std::uint32_t seed = 0; seed < 2000; ++seed) {
    sim::ErrorProcess f(m, seed);
    (void)f.measure(0.0, still);
    b0.push_back(f.gps_bias_ne_m().x());
    (void)f.measure(100.0, still);  // one correlation time later
    b1.push_back(f.gps_bias_ne_m().x());
    product.push_back(b0.back() * b1.back());
  }
  EXPECT_NEAR(sd(b0), 2.0, 0.12);
  EXPECT_NEAR(sd(b1), 2.0, 0.12);
  const double correlation = std::accumulate(product.begin(), product.end(), 0.0) / product.size() / 4.0;
  EXPECT_NEAR(correlation, std::exp(-1.0), 0.06);
}

TEST(ErrorModel, TimeOffsetsReportAnOlderState) {
  sim::ErrorModel m = sim::ErrorModel::none();
  m.state_time_offset_s = 0.02;
  m.ptu_time_offset_s = 0.05;
  sim::ErrorProcess p(m, 3);
  const sim::MeasuredState s = p.measure(10.0, moving);
  EXPECT_NEAR(s.position_ned_m.x(), moving(10.0).position_ned_m.x() - 0.2, 1e-9);  // 20 ms at 10 m/s
  EXPECT_NEAR(s.attitude.yaw_rad, 0.1 * 9.98, 1e-12);
  EXPECT_DOUBLE_EQ(s.t_s, 10.0);
}

TEST(ErrorModel, VibrationAndMisalignment) {
  sim::ErrorModel m = sim::ErrorModel::none();
  m.vibration_sd_deg = 0.4;
  m.vibration_hz = 5.0;
  m.mount_misalignment_deg = {0.0, 1.0, 0.0};
  sim::ErrorProcess p(m, 5);
  std::vector<double> angle;
  for (int k = 0; k < 2000; ++k) angle.push_back(Eigen::AngleAxisd(p.vibration(k * 0.0013)).angle());
  double rms = 0;
  for (double a : angle) rms += a * a;
  rms = std::sqrt(rms / angle.size());
  EXPECT_NEAR(rms, geo::deg_to_rad(0.4) * std::sqrt(3.0), geo::deg_to_rad(0.1));  // three axes
  const Eigen::Matrix3d r = p.true_mounting({}).rotation_ptu_from_camera;
  EXPECT_NEAR(Eigen::AngleAxisd(r).angle(), geo::deg_to_rad(1.0), 1e-12);
}

TEST(ErrorModel, SameSeedSameErrorsOtherSeedOthers) {
  const sim::ErrorModel m;
  sim::ErrorProcess a(m, 11), b(m, 11), c(m, 12);
  for (double t = 0; t < 1; t += 0.04) {
    const auto ma = a.measure(t, moving), mb = b.measure(t, moving), mc = c.measure(t, moving);
    EXPECT_EQ(ma.position_ned_m, mb.position_ned_m);
    EXPECT_NE(ma.position_ned_m, mc.position_ned_m);
  }
}
