// Publishing a map as it grows, and copying it on the ground.
#include <sar/fleet/map_sync.hpp>

#include <algorithm>

namespace sar::fleet {

MapPublisher::MapPublisher(std::filesystem::path onboard_map, VehiclePublisher& out)
    : file_(std::move(onboard_map)), out_(out) {}

int MapPublisher::publish_changes() {
  if (!map_) {
    if (!std::filesystem::exists(file_)) return 0;  // the detector has not made it yet
    map_.emplace(db::Database::open_existing(file_, {.read_only = true}));
  }
  int written = 0;
  for (const db::Location& l : map_->locations()) {
    const Key key{l.north_m, l.east_m, l.n_obs, l.t_frame_s, l.t_body_s, l.first_seen_s, l.last_seen_s,
                  static_cast<int>(l.status), l.colour_checked, l.look_t_frame_s, l.look_t_body_s, l.look_last_s,
                  l.look_confirmed};
    auto [it, fresh] = sent_.try_emplace(l.id, key);
    if (!fresh && it->second == key) continue;
    it->second = key;
    out_.publish(LocationSample{out_.vehicle_id(), l, map_->first_kept_observation_id(l.id)});
    ++written;
  }
  for (const db::BodyObservation& o : map_->body_observations_after(last_observation_id_)) {
    out_.publish(BodyObservationSample{out_.vehicle_id(), o});
    last_observation_id_ = o.id;
    ++body_observations_;
    ++written;
  }
  return written;
}

MapCopy::MapCopy(const std::filesystem::path& file, const geo::Geodetic& origin, const std::string& vehicle_id,
                 const std::string& mission)
    : file_(file), map_(db::Database::open(file, origin)) {
  // Its flight names the vehicle: two copies are never the same file (db::merge_maps refuses a map twice).
  (void)map_->add_flight(vehicle_id, mission, 0.0);
}

void MapCopy::apply(const std::vector<const LocationSample*>& locations,
                    const std::vector<const BodyObservationSample*>& observations) {
  db::Database::Transaction tx(*map_);
  for (const LocationSample* s : locations) {
    map_->store_location_copy(s->location);
    // What the vehicle pruned, the copy forgets (the merge counts the kept body frames).
    if (s->first_kept_observation_id > 0) map_->forget_observations_before(s->location.id, s->first_kept_observation_id);
    stored_[s->location.id] = s->first_kept_observation_id;
  }
  // Observations wait for their location (topics are not ordered with each other).
  std::vector<db::BodyObservation> waiting;
  waiting.swap(pending_);
  for (const BodyObservationSample* s : observations) waiting.push_back(s->observation);
  for (const auto& o : waiting) {
    if (stored_.count(o.location_id)) {
      store(o);
    } else {
      pending_.push_back(o);
    }
  }
  tx.commit();
}

void MapCopy::store(const db::BodyObservation& o) {
  // Counted as arrived whether kept or not: a late ground takes observations the vehicle has
  // pruned since, and the vehicle's count is of what it published.
  if (!observations_.insert(o.id).second) return;   // a repeat (a vehicle republishing)
  const auto kept = stored_.find(o.location_id);
  if (o.id < kept->second) return;                  // pruned on the vehicle already
  map_->store_body_observation_copy(o);
}

}  // namespace sar::fleet
