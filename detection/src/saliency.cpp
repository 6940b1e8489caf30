// The saliency map rules on the onboard database.
#include <sar/detection/saliency.hpp>

#include <algorithm>
#include <unordered_set>

namespace sar::detection {

const std::vector<Parameter<SaliencyConfig>>& saliency_parameters() {
  using C = SaliencyConfig;
  static const std::vector<Parameter<C>> table = [] {
    std::vector<Parameter<C>> t = inherited<C>(db::saliency_rule_parameters());
    t.push_back({"max_gap_s", "s", 0.001, 10.0, "largest dt credited between two frames", &C::max_gap_s});
    t.push_back({"first_frame_dt_s", "s", 0.0, 1.0, "dt credited by a flight's first frame", &C::first_frame_dt_s});
    t.push_back({"look_gap_s", "s", 0.001, 600.0,
                 "out of view longer than this (and than 1.5 frame intervals), a location's next frame in view "
                 "starts a new look (a look that passes the rule alone confirms it)",
                 &C::look_gap_s});
    return t;
  }();
  return table;
}

SaliencyMap::SaliencyMap(db::Database& db, std::int64_t flight_id, SaliencyConfig config)
    : db_(db), flight_id_(flight_id), config_(config) {
  validate_parameters(saliency_parameters(), config_, "saliency");
}

SaliencyUpdate SaliencyMap::update(double t_s, const geo::Polygon& footprint,
                                   const std::vector<SaliencyObservation>& candidates) {
  SaliencyUpdate u;
  // dt from the frame timestamps, capped: a dropout or a clock jump credits at most max_gap_s,
  // a timestamp going backwards credits nothing.
  u.dt_s = last_t_s_ ? std::clamp(t_s - *last_t_s_, 0.0, config_.max_gap_s) : config_.first_frame_dt_s;
  // A look ends out of view for look_gap_s, or for more than the frame interval: stills seconds
  // apart see a location in consecutive frames in one look.
  const double look_gap_s = std::max(config_.look_gap_s, last_t_s_ ? 1.5 * (t_s - *last_t_s_) : 0.0);
  const db::SaliencyRule& rule = config_.rule();

  db::Database::Transaction tx(db_);
  // 1. T_frame for every stored location in the footprint (R*Tree box, then the exact polygon).
  const geo::Box box = geo::bounding_box(footprint);
  std::vector<std::int64_t> in_view;
  for (auto& l : db_.locations_in_box(box.min_corner().y(), box.max_corner().y(), box.min_corner().x(),
                                      box.max_corner().x())) {
    if (!geo::contains(footprint, l.north_m, l.east_m)) continue;
    in_view.push_back(l.id);
    const db::LocationStatus before = l.status;
    l.credit_frame(t_s, u.dt_s, look_gap_s);
    l.judge(rule);
    db_.update_location_times(l);
    // More time in view can confirm a location by itself (p_body already above the threshold).
    if (l.status == db::LocationStatus::confirmed && before != db::LocationStatus::confirmed)
      u.newly_confirmed.push_back(l.id);
  }
  u.locations_in_view = static_cast<int>(in_view.size());

  // 2. Each candidate: excluded -> dropped; else the nearest location takes it, or a new one.
  std::vector<const SaliencyObservation*> kept;
  for (const auto& c : candidates) {
    if (db_.is_excluded(c.north_m, c.east_m)) {
      ++u.dropped_excluded;
    } else {
      kept.push_back(&c);
    }
  }
  u.frame_id = db_.add_frame(flight_id_, frame_index_, t_s, u.dt_s, static_cast<int>(kept.size()), u.dropped_excluded);
  // Each location gains at most one dt of T_frame and of T_body per frame, however many of this
  // frame's candidates it takes.
  std::unordered_set<std::int64_t> framed(in_view.begin(), in_view.end()), bodied;
  for (const SaliencyObservation* c : kept) {
    std::optional<db::Location> near = db_.nearest_location(c->north_m, c->east_m, config_.merge_radius_m);
    std::int64_t id = 0;
    int n_obs = 1;
    if (near) {
      const db::LocationStatus before = near->status;
      near->add_observation(c->north_m, c->east_m);
      near->colour_checked = near->colour_checked || c->colour_checked;
      // Seen, so in view, though outside the inset footprint: a body between two scan lines is
      // seen near both strips' edges and would otherwise never gain the time to be confirmed.
      if (framed.insert(near->id).second) near->credit_frame(t_s, u.dt_s, look_gap_s);
      if (c->body && bodied.insert(near->id).second) near->credit_body(u.dt_s);
      near->last_seen_s = t_s;
      near->judge(rule);
      db_.update_location(*near);
      if (near->status == db::LocationStatus::confirmed && before != db::LocationStatus::confirmed &&
          std::find(u.newly_confirmed.begin(), u.newly_confirmed.end(), near->id) == u.newly_confirmed.end())
        u.newly_confirmed.push_back(near->id);
      id = near->id;
      n_obs = near->n_obs;
      ++u.merged;
    } else {
      // A new location is in view this frame: it starts with this frame's dt.
      db::Location l;
      l.north_m = c->north_m;
      l.east_m = c->east_m;
      l.n_obs = 1;
      l.credit_frame(t_s, u.dt_s, look_gap_s);
      if (c->body) l.credit_body(u.dt_s);
      l.colour_checked = c->colour_checked;
      l.first_seen_s = l.last_seen_s = t_s;
      l.judge(rule);
      id = db_.insert_location(l);
      framed.insert(id);
      if (c->body) bodied.insert(id);
      ++u.created;
    }
    db_.insert_observation(id, u.frame_id, t_s, c->north_m, c->east_m, c->body, n_obs);
  }
  tx.commit();
  last_t_s_ = t_s;
  ++frame_index_;
  return u;
}

}  // namespace sar::detection
