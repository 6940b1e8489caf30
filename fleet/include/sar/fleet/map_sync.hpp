// A vehicle's onboard map published as it grows, and the ground station's copy of it: the copy
// holds what db::merge_maps reads of a map (its locations, and its body observations with their
// frames' time credit), so the ground's merge of the copies equals the merge of the onboard maps.
#pragma once

#include <sar/fleet/fleet.hpp>

#include <filesystem>
#include <map>
#include <optional>
#include <set>
#include <tuple>
#include <vector>

namespace sar::fleet {

class MapPublisher {
 public:
  /// `onboard_map`: the vehicle's map, written by its detector (read here read-only).
  MapPublisher(std::filesystem::path onboard_map, VehiclePublisher& out);
  /// Publishes every location that changed since the last call and every new body observation.
  /// @return samples written.
  int publish_changes();
  [[nodiscard]] std::int64_t locations_published() const { return static_cast<std::int64_t>(sent_.size()); }
  [[nodiscard]] std::int64_t body_observations_published() const { return body_observations_; }
  /// Lets go of the map (the detector's close then leaves it one file); the next call reopens it.
  void close() { map_.reset(); }

 private:
  std::filesystem::path file_;
  VehiclePublisher& out_;
  std::optional<db::Database> map_;
  using Key = std::tuple<double, double, int, double, double, double, double, int, bool, double, double, double, bool>;
  std::map<std::int64_t, Key> sent_;
  std::int64_t last_observation_id_ = 0, body_observations_ = 0;
};

/// The ground station's copy of one vehicle's map (a map file of the same schema).
class MapCopy {
 public:
  MapCopy(const std::filesystem::path& file, const geo::Geodetic& origin, const std::string& vehicle_id,
          const std::string& mission);
  /// Stores one batch of this vehicle's samples in one transaction; a body observation whose
  /// location has not arrived yet waits for it.
  void apply(const std::vector<const LocationSample*>& locations,
             const std::vector<const BodyObservationSample*>& observations);
  [[nodiscard]] std::int64_t locations() const { return static_cast<std::int64_t>(stored_.size()); }
  /// Body observations arrived (stored, or pruned by the vehicle since).
  [[nodiscard]] std::int64_t body_observations() const { return static_cast<std::int64_t>(observations_.size()); }
  [[nodiscard]] std::size_t pending() const { return pending_.size(); }
  [[nodiscard]] const std::filesystem::path& file() const { return file_; }
  /// The file with everything committed so far in it (WAL checkpointed), for a live merge.
  [[nodiscard]] const std::filesystem::path& checkpointed_file() {
    if (map_) map_->checkpoint();
    return file_;
  }
  /// Closes the file (a merge reads it whole).
  void close() { map_.reset(); }

 private:
  void store(const db::BodyObservation& o);
  std::filesystem::path file_;
  std::optional<db::Database> map_;
  std::map<std::int64_t, std::int64_t> stored_;  // location id -> first kept observation id
  std::set<std::int64_t> observations_;
  std::vector<db::BodyObservation> pending_;
};

}  // namespace sar::fleet
