// The saliency map (the paper's "over time" rules, Eq. 7) kept in the vehicle's onboard database:
// every stored location inside the camera footprint gains t_frame += dt; every geolocated
// candidate outside the excluded regions is merged into the nearest location within the merge
// radius (running mean position, t_body += dt when the colour classifier said body) or starts a
// new one; p_body = t_body / t_frame confirms a body after enough time in view. One database
// transaction per frame.
#pragma once

#include <sar/db/database.hpp>
#include <sar/detection/parameters.hpp>
#include <sar/geo/polygon.hpp>

#include <cstdint>
#include <optional>
#include <vector>

namespace sar::detection {

/// The map's rule (db::SaliencyRule, declared there) and how frame time is credited.
struct SaliencyConfig : db::SaliencyRule {
  double max_gap_s = 0.5;            ///< dt between frames is capped at this (a dropout credits no more)
  double first_frame_dt_s = 0.04;    ///< dt credited by the first frame (one PAL frame period)
  /// Out of view longer than this, a location's next frame in view starts a new look: a pass over
  /// a body lasts 4-12 s at the paper's 40 m and 10 m/s, the neighbouring strip returns 20 s or more
  /// later, and the footprint's edge flickers across a location for tenths of a second.
  double look_gap_s = 5.0;
  [[nodiscard]] const db::SaliencyRule& rule() const { return *this; }
};

[[nodiscard]] const std::vector<Parameter<SaliencyConfig>>& saliency_parameters();

/// One geolocated candidate of a frame.
struct SaliencyObservation {
  double north_m = 0, east_m = 0;
  bool body = false;           ///< the colour classifier fired (thermal-only: the thermal evidence held)
  bool colour_checked = true;  ///< false: no colour frame, `body` is thermal evidence alone
};

/// What one frame did to the map.
struct SaliencyUpdate {
  std::int64_t frame_id = 0;
  double dt_s = 0;
  int locations_in_view = 0;
  int merged = 0, created = 0, dropped_excluded = 0;
  std::vector<std::int64_t> newly_confirmed;  ///< locations whose status became confirmed this frame
};

class SaliencyMap {
 public:
  /// @param db the vehicle's onboard database (kept by reference)
  SaliencyMap(db::Database& db, std::int64_t flight_id, SaliencyConfig config = {});

  /// Applies one frame in one transaction: all of it or (on an exception) nothing.
  /// @param t_s the frame's capture time; @param footprint the camera's ground footprint (local)
  SaliencyUpdate update(double t_s, const geo::Polygon& footprint, const std::vector<SaliencyObservation>& candidates);

  [[nodiscard]] const SaliencyConfig& config() const { return config_; }

 private:
  db::Database& db_;
  std::int64_t flight_id_;
  SaliencyConfig config_;
  std::optional<double> last_t_s_;
  std::int64_t frame_index_ = 0;
};

}  // namespace sar::detection
