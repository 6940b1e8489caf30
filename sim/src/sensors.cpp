// Error processes: first-order Gauss-Markov GPS bias (stationary, so its spread is the configured
// one at every time), white noise on every reading, sinusoidal platform vibration with a random
// phase per axis.
#include "sar/sim/sensors.hpp"

#include <cmath>

namespace sar::sim {

ErrorProcess::ErrorProcess(const ErrorModel& model, std::uint32_t seed) : m_(model), rng_(seed) {
  std::uniform_real_distribution<double> phase(0.0, 2 * M_PI);
  for (int k = 0; k < 3; ++k) {
    vib_amp_rad_[k] = geo::deg_to_rad(m_.vibration_sd_deg) * std::sqrt(2.0);  // a sine's sd is amp / sqrt 2
    vib_phase_[k] = phase(rng_);
  }
}

void ErrorProcess::advance_bias(double t_s) {
  if (!started_) {
    bias_ = {m_.gps_bias_sd_m * n01_(rng_), m_.gps_bias_sd_m * n01_(rng_)};
    bias_t_s_ = t_s;
    started_ = true;
    return;
  }
  const double dt = std::max(0.0, t_s - bias_t_s_);
  if (dt == 0.0) return;
  const double a = std::exp(-dt / m_.gps_bias_tau_s);
  const double s = m_.gps_bias_sd_m * std::sqrt(1.0 - a * a);
  bias_ = a * bias_ + Eigen::Vector2d(s * n01_(rng_), s * n01_(rng_));
  bias_t_s_ = t_s;
}

MeasuredState ErrorProcess::measure(double t_image_s, const std::function<TrueState(double)>& truth) {
  advance_bias(t_image_s);
  const TrueState state = truth(t_image_s - m_.state_time_offset_s);
  const TrueState ptu = truth(t_image_s - m_.ptu_time_offset_s);
  MeasuredState out;
  out.t_s = t_image_s;
  out.position_ned_m = state.position_ned_m;
  out.position_ned_m.x() += bias_.x() + m_.gps_noise_sd_m * n01_(rng_);
  out.position_ned_m.y() += bias_.y() + m_.gps_noise_sd_m * n01_(rng_);
  out.position_ned_m.z() += m_.gps_alt_noise_sd_m * n01_(rng_);
  const double att = geo::deg_to_rad(m_.attitude_noise_sd_deg);
  out.attitude = state.attitude;
  out.attitude.roll_rad += att * n01_(rng_);
  out.attitude.pitch_rad += att * n01_(rng_);
  out.attitude.yaw_rad += att * n01_(rng_);
  const double p = geo::deg_to_rad(m_.ptu_noise_sd_deg);
  out.ptu = ptu.ptu;
  out.ptu.pan_rad += p * n01_(rng_);
  out.ptu.tilt_rad += p * n01_(rng_);
  return out;
}

geo::CameraMounting ErrorProcess::true_mounting(const geo::CameraMounting& nominal) const {
  geo::Attitude mis;
  mis.roll_rad = geo::deg_to_rad(m_.mount_misalignment_deg[0]);
  mis.pitch_rad = geo::deg_to_rad(m_.mount_misalignment_deg[1]);
  mis.yaw_rad = geo::deg_to_rad(m_.mount_misalignment_deg[2]);
  geo::CameraMounting out = nominal;
  out.rotation_ptu_from_camera = nominal.rotation_ptu_from_camera * geo::rotation_ned_from_body(mis);
  return out;
}

Eigen::Matrix3d ErrorProcess::vibration(double t_s) const {
  const double w = 2 * M_PI * m_.vibration_hz * t_s;
  geo::Attitude v;
  v.roll_rad = vib_amp_rad_[0] * std::sin(w + vib_phase_[0]);
  v.pitch_rad = vib_amp_rad_[1] * std::sin(w + vib_phase_[1]);
  v.yaw_rad = vib_amp_rad_[2] * std::sin(w + vib_phase_[2]);
  return geo::rotation_ned_from_body(v);
}

}  // namespace sar::sim
