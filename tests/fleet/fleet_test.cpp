// The fleet's topics over Cyclone DDS on loopback: what a vehicle publishes arrives whole, a late
// ground station gets the whole map, hostile samples never reach a map, a silent vehicle is lost,
// and the ground's copy of a map merges exactly as the onboard map does.
#include <sar/db/database.hpp>
#include <sar/fleet/fleet.hpp>
#include <sar/fleet/map_sync.hpp>

#include <gtest/gtest.h>

#include "test_data.hpp"

#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <functional>
#include <thread>

namespace {

using namespace sar;
using Clock = std::chrono::steady_clock;

const geo::Geodetic kOrigin{55.703, 13.405, 60.0};
const std::set<std::string> kFleet{"uav1", "uav2"};

// Each test its own partition: tests running side by side never see each other's samples.
fleet::Settings settings(const std::string& name) {
  fleet::Settings s;
  s.partition = "test-" + name + "-" + std::to_string(::getpid());
  return s;
}

template <typename T>
void append(std::vector<T>& to, std::vector<T>& from) {
  for (auto& x : from) to.push_back(std::move(x));
}

// Takes until `done` holds of everything taken, or timeout_s passes.
fleet::Taken take_until(fleet::GroundSubscriber& g, const std::function<bool(const fleet::Taken&)>& done,
                        double timeout_s = 10.0) {
  fleet::Taken all;
  const auto t0 = Clock::now();
  while (!done(all) && std::chrono::duration<double>(Clock::now() - t0).count() < timeout_s) {
    fleet::Taken t = g.take(0.1);
    append(all.states, t.states);
    append(all.locations, t.locations);
    append(all.body_observations, t.body_observations);
    append(all.confirmations, t.confirmations);
    append(all.health, t.health);
    append(all.rejected, t.rejected);
    append(all.lost, t.lost);
  }
  return all;
}

db::Location location(std::int64_t id, double north_m, double east_m) {
  db::Location l;
  l.id = id;
  l.north_m = north_m;
  l.east_m = east_m;
  l.n_obs = 3;
  l.m2_nn = 0.5;
  l.m2_ee = 0.25;
  l.t_frame_s = 6.0;
  l.t_body_s = 4.0;
  l.first_seen_s = 10.0;
  l.last_seen_s = 16.0;
  l.look_t_frame_s = 2.5;
  l.look_t_body_s = 0.5;
  l.look_last_s = 16.0;
  l.look_confirmed = true;
  l.status = db::LocationStatus::confirmed;
  return l;
}

fleet::Health health(const std::string& id, bool landed = false) {
  fleet::Health h;
  h.vehicle_id = id;
  h.phase = landed ? "landed" : "scan";
  h.t_s = 12.5;
  h.frames_processed = 300;
  h.landed = landed;
  return h;
}

TEST(Fleet, SamplesArriveAsPublished) {
  fleet::Participant ground_side(settings("arrive")), vehicle_side(settings("arrive"));
  fleet::GroundSubscriber ground(ground_side, kFleet);
  fleet::VehiclePublisher uav1(vehicle_side, "uav1");
  uav1.publish(health("uav1"));
  uav1.publish(fleet::LocationSample{"uav1", location(7, 12.25, -3.5), 4});
  uav1.publish(fleet::BodyObservationSample{"uav1", {11, 7, 5, 14.0, 0.04, 12.0, -3.25}});
  uav1.publish(fleet::Confirmation{"uav1", 7, 16.0, 12.25, -3.5, 0.67});
  const fleet::Taken t = take_until(ground, [](const fleet::Taken& a) {
    return !a.health.empty() && !a.locations.empty() && !a.body_observations.empty() && !a.confirmations.empty();
  });
  ASSERT_EQ(t.locations.size(), 1u);
  const db::Location& l = t.locations[0].location;
  EXPECT_EQ(t.locations[0].vehicle_id, "uav1");
  EXPECT_EQ(l.id, 7);
  EXPECT_DOUBLE_EQ(l.north_m, 12.25);
  EXPECT_DOUBLE_EQ(l.east_m, -3.5);
  EXPECT_EQ(l.n_obs, 3);
  EXPECT_DOUBLE_EQ(l.t_body_s, 4.0);
  EXPECT_DOUBLE_EQ(l.look_t_frame_s, 2.5);
  EXPECT_DOUBLE_EQ(l.look_t_body_s, 0.5);
  EXPECT_DOUBLE_EQ(l.look_last_s, 16.0);
  EXPECT_TRUE(l.look_confirmed);
  EXPECT_EQ(l.status, db::LocationStatus::confirmed);
  EXPECT_EQ(t.locations[0].first_kept_observation_id, 4);
  ASSERT_EQ(t.body_observations.size(), 1u);
  EXPECT_EQ(t.body_observations[0].observation.frame_id, 5);
  EXPECT_DOUBLE_EQ(t.body_observations[0].observation.frame_dt_s, 0.04);
  ASSERT_EQ(t.confirmations.size(), 1u);
  EXPECT_DOUBLE_EQ(t.confirmations[0].p_body, 0.67);
  ASSERT_FALSE(t.health.empty());
  EXPECT_EQ(t.health[0].frames_processed, 300);
  EXPECT_EQ(t.health[0].phase, "scan");
  EXPECT_TRUE(t.rejected.empty());
}

TEST(Fleet, AGroundStationStartedLateReceivesTheWholeMap) {
  fleet::Participant vehicle_side(settings("late"));
  fleet::VehiclePublisher uav2(vehicle_side, "uav2");
  constexpr int kLocations = 300;
  for (int i = 1; i <= kLocations; ++i) uav2.publish(fleet::LocationSample{"uav2", location(i, i * 1.5, 2.0), 0});
  // A location updated after it was first sent: the late joiner gets its last state.
  db::Location updated = location(5, 7.5, 2.0);
  updated.n_obs = 9;
  uav2.publish(fleet::LocationSample{"uav2", updated, 0});
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  fleet::Participant ground_side(settings("late"));
  fleet::GroundSubscriber ground(ground_side, kFleet);
  const fleet::Taken t = take_until(ground, [](const fleet::Taken& a) { return a.locations.size() >= kLocations; });
  ASSERT_EQ(t.locations.size(), static_cast<std::size_t>(kLocations));
  for (const auto& s : t.locations)
    if (s.location.id == 5) {
      EXPECT_EQ(s.location.n_obs, 9);
    }
}

TEST(Fleet, SamplesOfAVehicleNotInTheMissionNeverArrive) {
  fleet::Participant ground_side(settings("intruder")), other(settings("intruder")), own(settings("intruder"));
  fleet::GroundSubscriber ground(ground_side, kFleet);
  // In a partition of its own, which the ground does not read; and named from a vehicle's partition.
  fleet::VehiclePublisher intruder(other, "uav9"), uav1(own, "uav1");
  intruder.publish(fleet::LocationSample{"uav9", location(1, 1, 1), 0});
  intruder.publish(fleet::Confirmation{"uav9", 1, 2.0, 1, 1, 0.9});
  uav1.publish(fleet::LocationSample{"uav9", location(2, 1, 1), 0});
  const fleet::Taken t = take_until(ground, [](const fleet::Taken&) { return false; }, 2.0);
  EXPECT_TRUE(t.locations.empty());
  EXPECT_TRUE(t.confirmations.empty());
  ASSERT_EQ(t.rejected.size(), 1u);
  EXPECT_NE(t.rejected[0].find("'uav9' is not one of the mission's"), std::string::npos) << t.rejected[0];
}

TEST(Fleet, MalformedSamplesAreRefusedWithTheirReason) {
  fleet::Participant ground_side(settings("malformed")), vehicle_side(settings("malformed"));
  fleet::GroundSubscriber ground(ground_side, kFleet);
  fleet::VehiclePublisher uav1(vehicle_side, "uav1");
  db::Location nan = location(1, NAN, 0);
  db::Location more_body_than_frame = location(2, 0, 0);
  more_body_than_frame.t_body_s = 60;
  db::Location no_observation = location(3, 0, 0);
  no_observation.n_obs = 0;
  db::Location far = location(4, 5e6, 0);
  db::Location look_beyond_frames = location(6, 0, 0);
  look_beyond_frames.look_t_frame_s = 2.0;
  look_beyond_frames.look_t_body_s = 3.0;
  db::Location look_longer_than_location = location(7, 0, 0);
  look_longer_than_location.look_t_frame_s = 9.0;
  for (const auto& l : {nan, more_body_than_frame, no_observation, far, look_beyond_frames, look_longer_than_location})
    uav1.publish(fleet::LocationSample{"uav1", l, 0});
  uav1.publish(fleet::BodyObservationSample{"uav1", {1, 1, 1, INFINITY, 0.04, 0, 0}});
  uav1.publish(fleet::LocationSample{"uav1", location(5, 1, 1), 0});  // the one good sample
  const fleet::Taken t = take_until(ground, [](const fleet::Taken& a) { return a.rejected.size() >= 7 && !a.locations.empty(); });
  ASSERT_EQ(t.locations.size(), 1u);
  EXPECT_EQ(t.locations[0].location.id, 5);
  ASSERT_EQ(t.rejected.size(), 7u);
  const auto refused = [&](const std::string& what) {
    return std::any_of(t.rejected.begin(), t.rejected.end(), [&](const std::string& r) { return r.find(what) != std::string::npos; });
  };
  EXPECT_TRUE(refused("location 1 of uav1: a number is not finite"));
  EXPECT_TRUE(refused("location 2 of uav1: t_body_s outside [0, t_frame_s]"));
  EXPECT_TRUE(refused("location 3 of uav1: n_obs 0 below 1"));
  EXPECT_TRUE(refused("location 4 of uav1: beyond 1000 km"));
  EXPECT_TRUE(refused("location 6 of uav1: look_t_body_s outside [0, look_t_frame_s]"));
  EXPECT_TRUE(refused("location 7 of uav1: look_t_frame_s outside [0, t_frame_s]"));
  EXPECT_TRUE(refused("body observation 1 of uav1: a number is not finite"));
}

TEST(Fleet, ASecondProcessClaimingAVehicleIsRefused) {
  fleet::Participant ground_side(settings("claim")), first_side(settings("claim")), second_side(settings("claim"));
  fleet::GroundSubscriber ground(ground_side, kFleet);
  fleet::VehiclePublisher first(first_side, "uav1");
  first.publish(health("uav1"));
  first.publish(fleet::LocationSample{"uav1", location(1, 1, 1), 0});
  const fleet::Taken before = take_until(ground, [](const fleet::Taken& a) { return !a.locations.empty(); });
  ASSERT_EQ(before.locations.size(), 1u);
  fleet::VehiclePublisher second(second_side, "uav1");
  second.publish(health("uav1"));
  second.publish(fleet::LocationSample{"uav1", location(2, 40, 40), 0});
  const fleet::Taken after = take_until(ground, [](const fleet::Taken& a) { return a.rejected.size() >= 2; });
  EXPECT_TRUE(after.locations.empty());
  ASSERT_GE(after.rejected.size(), 2u);
  EXPECT_NE(after.rejected[0].find("a second process claims vehicle 'uav1'"), std::string::npos) << after.rejected[0];
}

TEST(Fleet, AVehicleThatFallsSilentIsLostAndMayComeBack) {
  fleet::Participant ground_side(settings("silent")), vehicle_side(settings("silent"));
  fleet::GroundSubscriber ground(ground_side, kFleet);
  auto uav2 = std::make_unique<fleet::VehiclePublisher>(vehicle_side, "uav2");
  uav2->publish(health("uav2"));
  const auto t0 = Clock::now();
  const fleet::Taken t = take_until(ground, [](const fleet::Taken& a) { return !a.lost.empty(); }, 10.0);
  const double after_s = std::chrono::duration<double>(Clock::now() - t0).count();
  ASSERT_EQ(t.lost, std::vector<std::string>{"uav2"});
  EXPECT_GT(after_s, 2.5);  // not before the lease (3 s)
  EXPECT_LT(after_s, 6.0);
  // A restarted process (another writer) speaks for the vehicle again.
  uav2.reset();
  fleet::Participant restarted_side(settings("silent"));
  fleet::VehiclePublisher restarted(restarted_side, "uav2");
  restarted.publish(health("uav2"));
  restarted.publish(fleet::LocationSample{"uav2", location(3, 2, 2), 0});
  const fleet::Taken back = take_until(ground, [](const fleet::Taken& a) { return !a.locations.empty(); });
  EXPECT_EQ(back.locations.size(), 1u);
  EXPECT_TRUE(back.rejected.empty()) << back.rejected.front();
}

TEST(Fleet, TheConfigurationKeepsTrafficOnLoopback) {
  const std::string xml = fleet::loopback_config();
  EXPECT_NE(xml.find("<NetworkInterface address=\"127.0.0.1\"/>"), std::string::npos);
  EXPECT_NE(xml.find("<AllowMulticast>false</AllowMulticast>"), std::string::npos);
  EXPECT_NE(xml.find("<Peer address=\"127.0.0.1\"/>"), std::string::npos);
  // And Cyclone DDS takes it: a participant made from it works (a config it refused would throw).
  fleet::Participant p(settings("config"));
  fleet::Settings bad = settings("config-bad");
  bad.domain_id = 3;
  bad.config_xml = "<CycloneDDS><Domain Id=\"any\"><General><AllowMulticast>maybe</AllowMulticast></General></Domain></CycloneDDS>";
  EXPECT_THROW(fleet::Participant{bad}, RuntimeFault);
}

// Cyclone DDS loads one set of security plugins per domain and process: each identity runs in a
// process of its own, as in the field. Forked before this process makes any DDS entity.
pid_t in_child(const std::function<int()>& body) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    int code = 3;
    try {
      code = body();
    } catch (const std::exception& e) {
      std::fprintf(stderr, "child: %s\n", e.what());
    }
    std::fflush(nullptr);
    ::_exit(code);
  }
  return pid;
}

int exit_code(pid_t pid) {
  int status = 0;
  ::waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST(Security, OnlyTheFleetsOwnCertificatesGetIn) {
  const auto dir = test::scratch_dir("fleet-security");
  // The highest domain the governance takes: a drawn domain may be it.
  fleet::Settings base = settings("security");
  base.domain_id = fleet::kMaxSecureDomainId;
  fleet::make_test_keys(dir / "keys", base.domain_id, base.partition, {"uav1", "uav2"});
  fleet::make_test_keys(dir / "other-ca", base.domain_id, base.partition, {"uav1"});
  const auto as = [&](const std::filesystem::path& keys, const std::string& who) {
    fleet::Settings s = base;
    s.keys_dir = keys.string();
    s.identity = who;
    return s;
  };
  // Publishes `sample` for 4 s as `vehicle`, on a participant with these settings.
  const auto publish_for_a_while = [](const fleet::Settings& s, const std::string& vehicle,
                                      std::vector<fleet::LocationSample> samples) {
    fleet::Participant p(s);
    fleet::VehiclePublisher out(p, vehicle);
    for (int k = 0; k < 40; ++k) {
      for (const auto& sample : samples) out.publish(sample);
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    return 0;
  };
  const pid_t legit = in_child([&] {
    // uav1's own writers, also naming another vehicle in a sample: refused by where it arrives.
    return publish_for_a_while(as(dir / "keys", "uav1"), "uav1",
                               {{"uav1", location(1, 5, 5), 0}, {"uav2", location(97, 5, 5), 0}});
  });
  const pid_t without_certificate =
      in_child([&] { return publish_for_a_while(base, "uav2", {{"uav2", location(99, 5, 5), 0}}); });
  const pid_t other_ca =
      in_child([&] { return publish_for_a_while(as(dir / "other-ca", "uav1"), "uav1", {{"uav1", location(98, 5, 5), 0}}); });
  const pid_t as_another = in_child([&] {
    // With uav1's certificate, as uav2: access control refuses the writers.
    fleet::Participant p(as(dir / "keys", "uav1"));
    try {
      fleet::VehiclePublisher out(p, "uav2");
      out.publish(fleet::LocationSample{"uav2", location(96, 5, 5), 0});
    } catch (const RuntimeFault& e) {
      return std::string(e.what()).find("Not Allowed By Security") != std::string::npos ? 0 : 4;
    }
    return 5;
  });
  {
    fleet::Participant ground_side(as(dir / "keys", "ground"));
    fleet::GroundSubscriber ground(ground_side, kFleet);
    const fleet::Taken t = take_until(ground, [](const fleet::Taken&) { return false; }, 5.0);
    std::set<std::int64_t> arrived;
    for (const auto& l : t.locations) arrived.insert(l.location.id);
    EXPECT_EQ(arrived, std::set<std::int64_t>{1});
    ASSERT_FALSE(t.rejected.empty());
    for (const auto& r : t.rejected)
      EXPECT_NE(r.find("naming vehicle 'uav2' arrived in the partition of 'uav1'"), std::string::npos) << r;
  }
  EXPECT_EQ(exit_code(legit), 0);
  EXPECT_EQ(exit_code(without_certificate), 0);
  EXPECT_EQ(exit_code(other_ca), 0);
  EXPECT_EQ(exit_code(as_another), 0);
  // Keys for a domain the governance cannot name: refused before Cyclone tries.
  fleet::Settings high = as(dir / "keys", "uav1");
  high.domain_id = fleet::kMaxSecureDomainId + 1;
  try {
    fleet::Participant p(high);
    ADD_FAILURE() << "a secured participant on domain 231";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("takes domain ids 0 to 230"), std::string::npos) << e.what();
  }
  // Keys that are not there: refused, the folder named.
  EXPECT_THROW(fleet::Participant{as(dir / "nowhere", "uav1")}, InputError);
  std::filesystem::remove_all(dir);
}

TEST(Security, TheKeyScriptRefusesWhatItCannotCertify) {
  const auto dir = test::scratch_dir("fleet-keys");
  EXPECT_THROW(fleet::make_test_keys(dir / "a", 0, "sar", {"uav 1"}), InputError);
  EXPECT_THROW(fleet::make_test_keys(dir / "b", 0, "sar/*", {"uav1"}), InputError);
  EXPECT_THROW(fleet::make_test_keys(dir / "c", 0, "sar", {"ground"}), InputError);
  // DDS goes to domain 232, but Cyclone DDS Security's governance parser takes no id above 230.
  try {
    fleet::make_test_keys(dir / "e", fleet::kMaxSecureDomainId + 1, "sar", {"uav1"});
    ADD_FAILURE() << "keys for domain 231";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("DOMAIN_ID must be 0..230"), std::string::npos) << e.what();
  }
  fleet::make_test_keys(dir / "d", 0, "sar", {"uav1"});
  EXPECT_THROW(fleet::make_test_keys(dir / "d", 0, "sar", {"uav1"}), InputError);  // never over old keys
  for (const char* f : {"ca.pem", "governance.p7s", "ground.pem", "ground.key", "ground-permissions.p7s", "uav1.pem",
                        "uav1-permissions.p7s"})
    EXPECT_TRUE(std::filesystem::exists(dir / "d" / f)) << f;
  std::filesystem::remove_all(dir);
}

// A map with a body split in two by the online merge (two locations seen in the same frames) and
// more observations than the map keeps: what the merge reads of it is what bounded retention left.
void write_onboard_map(const std::filesystem::path& file) {
  db::Database m = db::Database::open(file, kOrigin);
  const std::int64_t flight = m.add_flight("uav1", "test", 0.0);
  db::Database::Transaction tx(m);
  db::Location a = location(0, 10, 10), b = location(0, 11.5, 10.5);
  a.n_obs = b.n_obs = 1;
  a.id = m.insert_location(a);
  b.id = m.insert_location(b);
  a.n_obs = b.n_obs = 0;
  for (int k = 0; k < 400; ++k) {
    const std::int64_t frame = m.add_frame(flight, k, 10.0 + 0.04 * k, 0.04, 2, 0);
    a.n_obs += 1;
    m.insert_observation(a.id, frame, 10.0 + 0.04 * k, 10, 10, k % 3 == 0, a.n_obs);
    if (k % 2 == 0) {
      b.n_obs += 1;
      m.insert_observation(b.id, frame, 10.0 + 0.04 * k, 11.5, 10.5, k % 5 == 0, b.n_obs);
    }
  }
  a.t_frame_s = b.t_frame_s = 16.0;
  a.t_body_s = 5.4;
  b.t_body_s = 1.6;
  a.last_seen_s = b.last_seen_s = 26.0;
  m.update_location(a);
  m.update_location(b);
  tx.commit();
}

TEST(MapSync, TheGroundsCopyMergesAsTheOnboardMapDoes) {
  const auto dir = test::scratch_dir("map-sync");
  write_onboard_map(dir / "onboard.sqlite");
  fleet::Participant ground_side(settings("copy")), vehicle_side(settings("copy"));
  fleet::GroundSubscriber ground(ground_side, kFleet);
  fleet::VehiclePublisher uav1(vehicle_side, "uav1");
  fleet::MapPublisher publisher(dir / "onboard.sqlite", uav1);
  EXPECT_GT(publisher.publish_changes(), 2);
  EXPECT_EQ(publisher.publish_changes(), 0);  // nothing changed: nothing sent again
  fleet::MapCopy copy(dir / "copy.sqlite", kOrigin, "uav1", "test");
  const fleet::Taken t = take_until(ground, [&](const fleet::Taken& a) {
    return static_cast<std::int64_t>(a.locations.size()) >= publisher.locations_published() &&
           static_cast<std::int64_t>(a.body_observations.size()) >= publisher.body_observations_published();
  });
  std::vector<const fleet::LocationSample*> ls;
  std::vector<const fleet::BodyObservationSample*> bs;
  for (const auto& l : t.locations) ls.push_back(&l);
  for (const auto& b : t.body_observations) bs.push_back(&b);
  copy.apply({}, bs);  // observations before their locations: they wait
  EXPECT_GT(copy.pending(), 0u);
  copy.apply(ls, {});
  EXPECT_EQ(copy.pending(), 0u);
  copy.close();

  const db::Database onboard = db::Database::open_existing(dir / "onboard.sqlite", {.read_only = true});
  const db::Database copied = db::Database::open_existing(dir / "copy.sqlite", {.read_only = true});
  // Bounded retention pruned the oldest observations on board; the copy forgot the same ones.
  ASSERT_LT(onboard.query_int("SELECT count(*) FROM observations"), 600);
  EXPECT_EQ(onboard.query_int("SELECT count(*) FROM observations WHERE body = 1"),
            copied.query_int("SELECT count(*) FROM observations WHERE body = 1"));
  const std::vector<std::int64_t> ids{1, 2};
  EXPECT_DOUBLE_EQ(onboard.body_time_s(ids), copied.body_time_s(ids));
  EXPECT_GT(onboard.body_time_s(ids), 0.0);

  db::SaliencyRule rule;
  db::merge_maps({dir / "onboard.sqlite"}, dir / "merged-onboard.sqlite", rule);
  db::merge_maps({dir / "copy.sqlite"}, dir / "merged-copy.sqlite", rule);
  const auto a = db::Database::open_existing(dir / "merged-onboard.sqlite", {.read_only = true}).locations();
  const auto b = db::Database::open_existing(dir / "merged-copy.sqlite", {.read_only = true}).locations();
  ASSERT_EQ(a.size(), 1u);  // the split body merged into one
  ASSERT_EQ(b.size(), a.size());
  EXPECT_DOUBLE_EQ(a[0].north_m, b[0].north_m);
  EXPECT_DOUBLE_EQ(a[0].t_body_s, b[0].t_body_s);
  EXPECT_DOUBLE_EQ(a[0].t_frame_s, b[0].t_frame_s);
  EXPECT_EQ(a[0].status, b[0].status);
  std::filesystem::remove_all(dir);
}

}  // namespace
