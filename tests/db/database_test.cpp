#include <sar/db/database.hpp>
#include <sar/db/export.hpp>
#include <sar/geo/error.hpp>

#include "test_data.hpp"

#include <gtest/gtest.h>
#include <sqlite3.h>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <pugixml.hpp>
#include <set>
#include <thread>

namespace sar::db {
namespace {

const geo::Geodetic kOrigin{55.7, 13.4, 60.0};

void raw_exec(const std::filesystem::path& file, const std::string& sql) {
  sqlite3* h = nullptr;
  ASSERT_EQ(sqlite3_open(file.c_str(), &h), SQLITE_OK);
  char* err = nullptr;
  EXPECT_EQ(sqlite3_exec(h, sql.c_str(), nullptr, nullptr, &err), SQLITE_OK) << (err ? err : "");
  sqlite3_free(err);
  sqlite3_close(h);
}

Location at(double n, double e, int n_obs, double t_frame, double t_body) {
  Location l;
  l.north_m = n;
  l.east_m = e;
  l.n_obs = n_obs;
  l.t_frame_s = t_frame;
  l.t_body_s = t_body;
  l.status = SaliencyRule{}.status(t_frame, t_body);
  return l;
}

// Every map the fuzzer found a crash with (fuzz/regressions/map_db) is a clear refusal naming
// the file, read-only or not.
TEST(Database, FuzzerFindingsAreRefusedNamingTheFile) {
  const std::filesystem::path dir = std::filesystem::path(SAR_SOURCE_DIR) / "fuzz/regressions/map_db";
  const auto scratch = sar::test::scratch_dir("db-fuzz-regressions");
  int files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    ++files;
    const auto copy = scratch / entry.path().filename();
    std::filesystem::copy_file(entry.path(), copy);
    // Read-only first: that leaves the file byte for byte (a writer may switch it to WAL first).
    for (const bool read_only : {true, false}) {
      try {
        (void)Database::open_existing(copy, {.read_only = read_only});
        ADD_FAILURE() << entry.path() << " was opened";
      } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find(copy.string()), std::string::npos) << e.what();
      }
      if (read_only) {
        EXPECT_TRUE(sar::test::read_text(copy) == sar::test::read_text(entry.path())) << entry.path();
      }
    }
  }
  EXPECT_GE(files, 1);
  std::filesystem::remove_all(scratch);
}

TEST(Database, NewFileHasTheCurrentSchemaInWalMode) {
  const auto dir = sar::test::scratch_dir("db-new");
  Database db = Database::open(dir / "map.sqlite", kOrigin);
  EXPECT_EQ(db.schema_version(), Database::kSchemaVersion);
  EXPECT_EQ(db.query_text("PRAGMA journal_mode"), "wal");
  EXPECT_EQ(db.query_int("PRAGMA synchronous"), 1);  // NORMAL
  EXPECT_EQ(db.query_text("PRAGMA integrity_check"), "ok");
  EXPECT_NEAR(db.frame().origin().lat_deg, 55.7, 1e-12);
  Database full = Database::open(dir / "full.sqlite", kOrigin, {.synchronous = Synchronous::full});
  EXPECT_EQ(full.query_int("PRAGMA synchronous"), 2);
}

TEST(Database, ReopensWithItsOwnOrigin) {
  const auto dir = sar::test::scratch_dir("db-reopen");
  { Database db = Database::open(dir / "map.sqlite", kOrigin); }
  Database again = Database::open(dir / "map.sqlite", {10.0, 20.0, 0.0});  // origin of an existing map wins
  EXPECT_NEAR(again.frame().origin().lon_deg, 13.4, 1e-12);
}

class Migration : public ::testing::TestWithParam<int> {};

// A flight writes through the WAL for hours: the background checkpoints must copy it into the
// map and let it start again, or the WAL grows by the map's every write (200 MB in the paper
// mission's 80 s, its map 5 MB). The bound leaves room for a loaded machine's late checkpoints.
TEST(Database, TheWalStaysSmallWhileAFlightWritesFrameAfterFrame) {
  const auto dir = sar::test::scratch_dir("db-wal");
  const auto file = dir / "map.sqlite";
  Database db = Database::open(file, kOrigin, {.checkpoint_interval_ms = 50});
  const std::int64_t flight = db.add_flight("uav1", "wal", 0.0);
  std::uintmax_t largest_wal_bytes = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; std::chrono::steady_clock::now() - t0 < std::chrono::milliseconds(2000); ++i) {
    Database::Transaction tx(db);
    const std::int64_t frame = db.add_frame(flight, i, 0.04 * i, 0.04, 2, 0);
    const std::int64_t id = db.insert_location(at(0.4 * i, 0, 1, 0.04, 0.04));
    db.insert_observation(id, frame, 0.04 * i, 0.4 * i, 0, true, 1);
    tx.commit();
    largest_wal_bytes = std::max(largest_wal_bytes, std::filesystem::file_size(file.string() + "-wal"));
    std::this_thread::sleep_for(std::chrono::microseconds(200));  // still tens of times a camera's rate
  }
  const std::uintmax_t map_bytes = std::filesystem::file_size(file);
  std::printf("map %ju bytes, largest WAL %ju bytes, locations %lld\n", map_bytes, largest_wal_bytes,
              static_cast<long long>(db.count_rows("locations")));
  EXPECT_GT(map_bytes, 100u << 10) << "nothing was checkpointed into the map";
  EXPECT_LT(largest_wal_bytes, 16u << 20);  // 59 MB with PASSIVE checkpoints alone
}

// A final checkpoint while the background connection checkpoints every millisecond: each one
// succeeds (they raced: "database is locked" in about 2 % of flights' last checkpoints).
TEST(Database, ACheckpointNeverRacesTheBackgroundOne) {
  const auto dir = sar::test::scratch_dir("db-checkpoints");
  Database db = Database::open(dir / "map.sqlite", kOrigin, {.checkpoint_interval_ms = 1});
  const std::int64_t flight = db.add_flight("uav1", "race", 0.0);
  for (int i = 0; i < 300; ++i) {
    Database::Transaction tx(db);
    const std::int64_t frame = db.add_frame(flight, i, 0.04 * i, 0.04, 2, 0);
    db.insert_observation(db.insert_location(at(0.4 * i, 0, 1, 0.04, 0.04)), frame, 0.04 * i, 0.4 * i, 0,
                          true, 1);
    tx.commit();
    ASSERT_NO_THROW(db.checkpoint()) << "checkpoint " << i;
  }
  EXPECT_EQ(db.count_rows("locations"), 300);
}

// The maps a mission leaves are handed over as files: one file each, with nothing beside it that a
// copy could forget, however many read-only readers opened it after the writer closed.
TEST(Database, AClosedMapIsOneFileAndReadersLeaveNothingBesideIt) {
  const auto dir = sar::test::scratch_dir("db-closed");
  const auto file = dir / "map.sqlite";
  const auto beside = [&](const char* suffix) { return std::filesystem::exists(file.string() + suffix); };
  {
    Database other = Database::open(file, kOrigin);
    std::chrono::steady_clock::time_point t0;
    {
      Database db = Database::open_existing(file);
      Database::Transaction tx(db);
      db.insert_location(at(1, 2, 3, 4.0, 2.0));
      tx.commit();
      EXPECT_TRUE(beside("-wal"));  // while open it writes through the WAL
      { Database reader = Database::open_existing(file, {.read_only = true}); }
      t0 = std::chrono::steady_clock::now();
    }
    // The first writer closed while a second was open: WAL mode stays for the second, the close
    // did not wait out the busy timeout (5 s), and the second still writes.
    EXPECT_TRUE(beside("-wal"));
    EXPECT_EQ(other.query_text("PRAGMA journal_mode"), "wal");
    Database::Transaction tx(other);
    other.insert_location(at(5, 6, 3, 4.0, 2.0));
    tx.commit();
    EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::milliseconds(2500));
  }
  EXPECT_FALSE(beside("-wal"));
  EXPECT_FALSE(beside("-shm"));
  {
    const Database reader = Database::open_existing(file, {.read_only = true});
    ASSERT_EQ(reader.locations().size(), 2u);
    EXPECT_DOUBLE_EQ(reader.locations()[0].east_m, 2.0);
  }
  EXPECT_FALSE(beside("-wal"));
  EXPECT_FALSE(beside("-shm"));
  Database again = Database::open_existing(file);  // a writer goes back to WAL for its readers
  EXPECT_EQ(again.query_text("PRAGMA journal_mode"), "wal");
}

TEST_P(Migration, FromEveryOlderVersionKeepsTheData) {
  const int from = GetParam();
  const auto dir = sar::test::scratch_dir("db-migrate");
  const auto file = dir / "old.sqlite";
  Database::create_at_version(file, kOrigin, from);
  raw_exec(file,
           "INSERT INTO flights (vehicle_id) VALUES ('uav1');"
           "INSERT INTO locations (north_m, east_m, lat_deg, lon_deg, n_obs, t_frame_s, t_body_s, first_seen_s, "
           "last_seen_s, status) VALUES (1.5, -2.5, 55.7, 13.4, 3, 6.0, 4.0, 1.0, 7.0, 'confirmed');"
           "INSERT INTO locations_rtree VALUES (1, 1.5, 1.5, -2.5, -2.5);");
  {
    // Read-only (a flight of an earlier build analysed after landing): read through a migrated
    // copy in memory, the file left byte for byte.
    const std::string before = sar::test::read_text(file);
    const Database reader = Database::open_existing(file, {.read_only = true});
    ASSERT_EQ(reader.locations().size(), 1u);
    EXPECT_DOUBLE_EQ(reader.locations()[0].t_body_s, 4.0);
    EXPECT_EQ(reader.nearest_location(1.0, -2.0, 1.0)->id, 1);
    EXPECT_TRUE(sar::test::read_text(file) == before);
  }
  Database db = Database::open(file, kOrigin);
  EXPECT_EQ(db.schema_version(), Database::kSchemaVersion);
  const auto all = db.locations();
  ASSERT_EQ(all.size(), 1u);
  EXPECT_DOUBLE_EQ(all[0].north_m, 1.5);
  EXPECT_DOUBLE_EQ(all[0].t_body_s, 4.0);
  EXPECT_EQ(all[0].status, sar::db::LocationStatus::confirmed);
  EXPECT_DOUBLE_EQ(all[0].m2_nn, 0.0);  // added by migration 2
  // Migration 5: no look kept, so the location stands by its whole times, as it did.
  EXPECT_DOUBLE_EQ(all[0].look_t_frame_s, 0.0);
  EXPECT_FALSE(all[0].look_confirmed);
  EXPECT_EQ(SaliencyRule{}.status(all[0]), sar::db::LocationStatus::confirmed);
  EXPECT_EQ(db.query_text("SELECT value FROM map_settings WHERE key = 'observations_per_location'"), "200");
  EXPECT_EQ(db.map_uid().size(), 32u);  // migration 6: the map draws its identity
  EXPECT_EQ(db.holds_maps().size(), 1u);
  EXPECT_EQ(db.nearest_location(1.0, -2.0, 1.0)->id, 1);
  EXPECT_EQ(db.query_text("PRAGMA integrity_check"), "ok");
}

INSTANTIATE_TEST_SUITE_P(OlderVersions, Migration, ::testing::Range(1, Database::kSchemaVersion));

// A newer schema, or a negative one (a tampered file), is refused, read-only or not, the file
// untouched.
TEST(Database, NewerSchemaIsRefusedAndTheFileUntouched) {
  for (const auto& [version, says] : {std::pair{99, "newer"}, std::pair{-2147483647 - 1, "-2147483648 is not a map's"}}) {
    const auto dir = sar::test::scratch_dir("db-newer");
    const auto file = dir / "future.sqlite";
    { Database db = Database::open(file, kOrigin); }
    raw_exec(file, "PRAGMA journal_mode = DELETE; PRAGMA user_version = " + std::to_string(version) + ";");
    const std::string before = sar::test::read_text(file);
    for (const bool read_only : {true, false}) {
      try {
        (void)Database::open_existing(file, {.read_only = read_only});
        ADD_FAILURE() << "schema " << version << " opened";
      } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find(file.string() + ": schema version"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find(says), std::string::npos) << e.what();
      }
      EXPECT_EQ(sar::test::read_text(file), before);
      EXPECT_FALSE(std::filesystem::exists(dir / "future.sqlite-wal"));
    }
  }
}

TEST(Database, ForeignFilesAreRefusedUntouched) {
  const auto dir = sar::test::scratch_dir("db-foreign");
  { std::ofstream(dir / "notes.sqlite") << "these are my notes, not a database\n"; }
  const std::string before = sar::test::read_text(dir / "notes.sqlite");
  try {
    (void)Database::open(dir / "notes.sqlite", kOrigin);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("not an SQLite database"), std::string::npos) << e.what();
  }
  EXPECT_EQ(sar::test::read_text(dir / "notes.sqlite"), before);
  // An SQLite file of someone else's.
  raw_exec(dir / "other.sqlite", "PRAGMA journal_mode = DELETE; CREATE TABLE t (x);");
  const std::string other = sar::test::read_text(dir / "other.sqlite");
  EXPECT_THROW((void)Database::open(dir / "other.sqlite", kOrigin), InputError);
  EXPECT_EQ(sar::test::read_text(dir / "other.sqlite"), other);
  EXPECT_THROW((void)Database::open_existing(dir / "absent.sqlite"), InputError);
}

TEST(Location, WelfordCovarianceAndEllipse) {
  Location l = at(0, 0, 1, 0, 0);
  l.north_m = 10;
  l.east_m = 0;
  // Points spread 2 m north-south, 0.5 m east-west.
  for (const auto& [n, e] : std::vector<std::pair<double, double>>{{12, 0.5}, {8, -0.5}, {12, -0.5}, {8, 0.5}})
    l.add_observation(n, e);
  EXPECT_EQ(l.n_obs, 5);
  EXPECT_NEAR(l.north_m, 10.0, 1e-12);
  const Eigen::Matrix2d c = l.covariance();
  EXPECT_NEAR(c(0, 0), 16.0 / 4, 1e-12);
  EXPECT_NEAR(c(1, 1), 1.0 / 4, 1e-12);
  EXPECT_NEAR(c(0, 1), 0.0, 1e-12);
  const ErrorEllipse e = l.error_ellipse_95();
  EXPECT_NEAR(e.semi_major_m, std::sqrt(5.991464547 * 4.0), 1e-6);
  EXPECT_NEAR(e.semi_minor_m, std::sqrt(5.991464547 * 0.25), 1e-6);
  EXPECT_NEAR(std::min(e.major_azimuth_deg, 180 - e.major_azimuth_deg), 0.0, 1e-6);  // along north
}

TEST(Database, SpatialQueries) {
  const auto dir = sar::test::scratch_dir("db-spatial");
  Database db = Database::open(dir / "map.sqlite", kOrigin);
  Database::Transaction tx(db);
  for (int i = 0; i < 100; ++i) db.insert_location(at(i * 10.0, -i * 5.0, 1, 0.04, 0));
  tx.commit();
  EXPECT_EQ(db.locations_in_box(15, 45, -1000, 1000).size(), 3u);  // 20, 30, 40
  const auto near = db.nearest_location(31, -14, 3.0);
  ASSERT_TRUE(near);
  EXPECT_DOUBLE_EQ(near->north_m, 30.0);
  EXPECT_FALSE(db.nearest_location(35, -17.5, 3.0));
}

TEST(Database, IndexBoxFollowsTheMeanWithoutLosingIt) {
  const auto dir = sar::test::scratch_dir("db-index-box");
  Database db = Database::open(dir / "map.sqlite", kOrigin);
  db.insert_location(at(100.0, 100.0, 1, 0.04, 0));
  // Small moves stay inside the index box (no R*Tree write); large ones move the box. Either
  // way the queries find the location at its mean and only there.
  for (const double step_m : {0.2, 0.2, 1.5, 3.0}) {
    Location l = *db.nearest_location(db.locations().front().north_m, db.locations().front().east_m, 0.01);
    ASSERT_TRUE(l.index_box);
    l.north_m += step_m;
    db.update_location(l);
    const auto found = db.nearest_location(l.north_m, l.east_m, 0.01);
    ASSERT_TRUE(found) << "after a step of " << step_m;
    EXPECT_TRUE(found->index_box->contains(l.north_m, l.east_m));
    EXPECT_EQ(db.locations_in_box(l.north_m - 0.01, l.north_m + 0.01, l.east_m - 0.01, l.east_m + 0.01).size(), 1u);
    // A box query that ends just short of the mean does not return it, even inside the index box.
    EXPECT_TRUE(db.locations_in_box(l.north_m - 1.0, l.north_m - 0.01, l.east_m - 1, l.east_m + 1).empty());
  }
}

TEST(Merge, TwoMapsWithOverlappingLocations) {
  const auto dir = sar::test::scratch_dir("db-merge");
  {
    Database a = Database::open(dir / "a.sqlite", kOrigin);
    Database::Transaction tx(a);
    a.insert_location(at(0, 0, 10, 3.0, 2.0));       // seen by both
    a.insert_location(at(100, 100, 5, 6.0, 1.0));    // only by a
    tx.commit();
  }
  {
    // b has its own origin, 50 m east of a's.
    Database b = Database::open(dir / "b.sqlite", geo::LocalFrame(kOrigin).to_geodetic({0, 50, 0}));
    Database::Transaction tx(b);
    b.insert_location(at(2.0, -50.0 + 1.0, 30, 4.0, 3.0));  // (2, 1) in a's frame: 2.2 m from a's first
    tx.commit();
  }
  const int n = merge_maps({dir / "a.sqlite", dir / "b.sqlite"}, dir / "merged.sqlite", SaliencyRule{});
  EXPECT_EQ(n, 2);
  Database m = Database::open_existing(dir / "merged.sqlite");
  const auto both = m.nearest_location(1, 1, 3.0);
  ASSERT_TRUE(both);
  EXPECT_EQ(both->n_obs, 40);
  EXPECT_NEAR(both->t_frame_s, 7.0, 1e-9);
  EXPECT_NEAR(both->t_body_s, 5.0, 1e-9);
  EXPECT_NEAR(both->north_m, (0 * 10 + 2.0 * 30) / 40.0, 1e-3);  // weighted by observations
  EXPECT_NEAR(both->east_m, (0 * 10 + 1.0 * 30) / 40.0, 1e-3);
  EXPECT_EQ(both->status, sar::db::LocationStatus::confirmed);  // 7 s seen, p = 0.71: neither map alone was sure
  EXPECT_GT(both->covariance()(0, 0), 0.0);  // the two groups' offset is scatter
  EXPECT_THROW(merge_maps({dir / "a.sqlite"}, dir / "merged.sqlite", {}), InputError);  // no overwrite
}

// A merged map holds its inputs (merged_from): merged again with one of them, or with another
// merged map of one of them, that map's time would count twice, so the merge is refused, naming
// both files and writing nothing. Merged with a new vehicle's map, it holds all three.
TEST(Merge, AMapIsNeverMergedTwiceThroughAMergedMap) {
  const auto dir = sar::test::scratch_dir("db-merge-twice");
  for (const char* name : {"a.sqlite", "b.sqlite", "c.sqlite"}) {
    Database db = Database::open(dir / name, kOrigin);
    Database::Transaction tx(db);
    db.insert_location(at(0, 0, 10, 3.0, 2.0));
    tx.commit();
  }
  const std::string a_uid = Database::open_existing(dir / "a.sqlite").map_uid(),
                    b_uid = Database::open_existing(dir / "b.sqlite").map_uid(),
                    c_uid = Database::open_existing(dir / "c.sqlite").map_uid();
  EXPECT_EQ(a_uid.size(), 32u);
  EXPECT_NE(a_uid, b_uid);  // every map draws its own
  ASSERT_EQ(merge_maps({dir / "a.sqlite", dir / "b.sqlite"}, dir / "ab.sqlite", SaliencyRule{}), 1);
  const Database ab = Database::open_existing(dir / "ab.sqlite", {.read_only = true});
  const std::vector<std::string> holds = ab.holds_maps();
  ASSERT_EQ(holds.size(), 3u);
  EXPECT_EQ(holds[0], ab.map_uid());
  EXPECT_EQ(std::set<std::string>(holds.begin() + 1, holds.end()), (std::set<std::string>{a_uid, b_uid}));
  auto refusal = [&](const std::vector<std::filesystem::path>& inputs) {
    try {
      (void)merge_maps(inputs, dir / "twice.sqlite", SaliencyRule{});
      return std::string("merged");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
  };
  for (const auto& inputs : std::vector<std::vector<std::filesystem::path>>{{dir / "ab.sqlite", dir / "a.sqlite"},
                                                                            {dir / "b.sqlite", dir / "ab.sqlite"}}) {
    const std::string why = refusal(inputs);
    EXPECT_NE(why.find(inputs[0].string()), std::string::npos) << why;
    EXPECT_NE(why.find(inputs[1].string()), std::string::npos) << why;
    EXPECT_NE(why.find("would count twice"), std::string::npos) << why;
    EXPECT_FALSE(std::filesystem::exists(dir / "twice.sqlite"));
    EXPECT_FALSE(std::filesystem::exists(dir / "twice.sqlite.partial"));
  }
  // Two merged maps sharing a vehicle's map.
  ASSERT_EQ(merge_maps({dir / "a.sqlite", dir / "c.sqlite"}, dir / "ac.sqlite", SaliencyRule{}), 1);
  EXPECT_NE(refusal({dir / "ab.sqlite", dir / "ac.sqlite"}).find(a_uid), std::string::npos);
  // A new vehicle's map: merged, and the result holds all three vehicles' maps.
  ASSERT_EQ(merge_maps({dir / "ab.sqlite", dir / "c.sqlite"}, dir / "abc.sqlite", SaliencyRule{}), 1);
  const std::vector<std::string> all = Database::open_existing(dir / "abc.sqlite").holds_maps();
  EXPECT_EQ(all.size(), 5u);  // its own, ab's, a's, b's and c's
  for (const std::string& uid : {a_uid, b_uid, c_uid}) EXPECT_NE(std::find(all.begin(), all.end(), uid), all.end());
  // A tampered identity is refused on open, naming the file and the key.
  {
    Database db = Database::open(dir / "tampered.sqlite", kOrigin);
  }
  raw_exec(dir / "tampered.sqlite", "PRAGMA journal_mode = DELETE;");
  const std::string fresh = sar::test::read_text(dir / "tampered.sqlite");
  // Each tampering, on a fresh copy of the same map: what the refusal must say.
  const std::vector<std::pair<std::string, std::string>> tamperings = {
      {"UPDATE map_settings SET value = 'x''; DROP' WHERE key = 'map_uid';", "map_settings map_uid 'x'; DROP'"},
      {"DELETE FROM map_settings WHERE key = 'map_uid';", "holds 0 map_uid rows"},
      // A second identity (the key's uniqueness gone with a rebuilt table).
      {"CREATE TABLE s AS SELECT * FROM map_settings; DROP TABLE map_settings; ALTER TABLE s RENAME TO map_settings;"
       "INSERT INTO map_settings VALUES ('map_uid', '" + b_uid + "');",
       "holds 2 map_uid rows"},
      // A held map's uid in upper case would hold that map a second time, under another name.
      {"INSERT INTO merged_from VALUES ('" + [&] {
         std::string upper = a_uid;
         for (char& c : upper) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
         return upper;
       }() + "', 'a');",
       "merged_from map_uid"},
      {"INSERT INTO merged_from VALUES (NULL, 'y');", "merged_from map_uid ''"},
  };
  for (const auto& [sql, says] : tamperings) {
    { std::ofstream(dir / "tampered.sqlite", std::ios::binary | std::ios::trunc) << fresh; }
    raw_exec(dir / "tampered.sqlite", sql);
    const std::string before = sar::test::read_text(dir / "tampered.sqlite");
    // Read-only first: that attempt leaves the file byte for byte (a writer's attempt may switch
    // the journal to WAL before it reads the identity; it changes no row).
    for (const bool read_only : {true, false}) {
      try {
        (void)Database::open_existing(dir / "tampered.sqlite", {.read_only = read_only});
        ADD_FAILURE() << "opened after: " << sql;
      } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find("tampered.sqlite: "), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find(says), std::string::npos) << sql << " -> " << e.what();
      }
      if (read_only) {
        EXPECT_TRUE(sar::test::read_text(dir / "tampered.sqlite") == before) << sql;
      }
    }
  }
}

// A location seen from first_s to last_s.
Location seen(Location l, double first_s, double last_s) {
  l.first_seen_s = first_s;
  l.last_seen_s = last_s;
  return l;
}

TEST(Merge, ASplitLocationOfOneFlightCountsItsFramesOnce) {
  // The online merge can leave one body as two locations 2.5 m apart, both in view in the same
  // frames: merging them must not count those frames twice (p_body would halve). The same map's
  // locations seen at other times, and other maps' locations, add up.
  const auto dir = sar::test::scratch_dir("db-merge-split");
  {
    Database a = Database::open(dir / "a.sqlite", kOrigin);
    Database::Transaction tx(a);
    a.insert_location(seen(at(0, 0, 290, 9.3, 9.3), 97.5, 109.4));   // the body, classified throughout
    a.insert_location(seen(at(0, 2.5, 99, 9.4, 0.04), 99.0, 110.4));  // its split-off part, same frames
    a.insert_location(seen(at(50, 0, 100, 6.0, 5.0), 10.0, 16.0));    // a body seen on one pass...
    a.insert_location(seen(at(50, 2.0, 80, 4.0, 1.0), 300.0, 304.0));  // ...and again on a later one
    tx.commit();
  }
  {
    Database b = Database::open(dir / "b.sqlite", kOrigin);
    Database::Transaction tx(b);
    b.insert_location(seen(at(50, 1.0, 50, 3.0, 2.0), 100.0, 103.0));  // the other vehicle saw it too
    tx.commit();
  }
  ASSERT_EQ(merge_maps({dir / "a.sqlite", dir / "b.sqlite"}, dir / "merged.sqlite", SaliencyRule{}), 2);
  Database m = Database::open_existing(dir / "merged.sqlite");
  const auto body = m.nearest_location(0, 1, 3.0);
  ASSERT_TRUE(body);
  EXPECT_EQ(body->n_obs, 389);
  EXPECT_NEAR(body->t_frame_s, 9.4, 1e-9);  // the longer of the two, not 18.7
  EXPECT_NEAR(body->t_body_s, 9.3, 1e-9);
  EXPECT_EQ(body->status, sar::db::LocationStatus::confirmed);
  const auto twice = m.nearest_location(50, 1, 3.0);
  ASSERT_TRUE(twice);
  EXPECT_NEAR(twice->t_frame_s, 6.0 + 4.0 + 3.0, 1e-9);  // two passes of a, one of b
  EXPECT_NEAR(twice->t_body_s, 5.0 + 1.0 + 2.0, 1e-9);
}

// A location counts the frames that see its position after its last observation too: a warm patch
// 5-6 m from a body, observed for 1.4 s just before the body was, stayed in view with it for 9.4 s.
// Those frames are the body's frames: merged as if seen at another time, the body's p_body fell
// from 0.57 to 0.31 and the paper mission lost a body it had confirmed onboard.
TEST(Merge, ALocationInViewAfterItsLastObservationSharedThoseFrames) {
  const auto dir = sar::test::scratch_dir("db-merge-in-view");
  {
    Database a = Database::open(dir / "a.sqlite", kOrigin);
    Database::Transaction tx(a);
    a.insert_location(seen(at(0, 0, 285, 11.04, 6.24), 72.2, 83.3));  // the body
    a.insert_location(seen(at(5.0, 0, 9, 9.36, 0.0), 70.5, 71.9));   // the patch, in view until ~80 s
    tx.commit();
  }
  ASSERT_EQ(merge_maps({dir / "a.sqlite"}, dir / "merged.sqlite", SaliencyRule{}), 2);
  Database m = Database::open_existing(dir / "merged.sqlite");
  const auto body = m.nearest_location(0, 0, 3.0);
  ASSERT_TRUE(body);
  EXPECT_NEAR(body->t_frame_s, 11.04, 1e-9);
  EXPECT_NEAR(body->t_body_s, 6.24, 1e-9);
  EXPECT_EQ(body->status, sar::db::LocationStatus::confirmed);
  ASSERT_TRUE(m.nearest_location(5.0, 0, 0.5));  // seen together with the body, 5 m away: another location
}

// The paper mission with realistic rendering, seed 4: a body confirmed onboard on its second pass
// (10.6 of 10.6 s) that the first pass had seen at the frame's edge, unclassified, for 18.4 s; the
// merged map lost it. Seed 2: a body the online map held as two locations 1.2 m apart, observed in
// the same frames, one classified in some frames and the other in others (never both): 5.0 and
// 4.8 of 11 s each, 8.6 s together. Two warm patches seen together, each classified in 0.4 of the
// frames, the same frames, stay what they are.
TEST(Merge, OneConfirmingLookIsEnoughAndPartsOfOneLookShareTheirFrames) {
  const auto dir = sar::test::scratch_dir("db-merge-looks");
  {
    Database a = Database::open(dir / "a.sqlite", kOrigin);
    Database::Transaction tx(a);
    a.insert_location(seen(at(100, 0, 269, 10.64, 10.56), 230.8, 241.6));  // pass 2: confirmed
    a.insert_location(seen(at(100, 5.0, 11, 18.4, 0.0), 94.2, 104.9));     // pass 1: never classified
    // Twenty frames of 0.5 s; halves of a body classified in frames 0-7 and 8-15; two patches
    // classified in frames 0-7 both.
    const std::int64_t flight = a.add_flight("uav1", "m", 0.0);
    const std::int64_t half_a = a.insert_location(seen(at(0, 0, 20, 10.0, 4.0), 100.0, 110.0));
    const std::int64_t half_b = a.insert_location(seen(at(0, 1.2, 20, 10.0, 4.0), 100.0, 110.0));
    const std::int64_t patch_a = a.insert_location(seen(at(200, 0, 20, 10.0, 4.0), 100.0, 110.0));
    const std::int64_t patch_b = a.insert_location(seen(at(200, 1.2, 20, 10.0, 4.0), 100.0, 110.0));
    for (int k = 0; k < 20; ++k) {
      const double t = 100.0 + 0.5 * k;
      const std::int64_t f = a.add_frame(flight, k, t, 0.5, 4, 0);
      a.insert_observation(half_a, f, t, 0, 0, k < 8, k + 1);
      a.insert_observation(half_b, f, t, 0, 1.2, k >= 8 && k < 16, k + 1);
      a.insert_observation(patch_a, f, t, 200, 0, k < 8, k + 1);
      a.insert_observation(patch_b, f, t, 200, 1.2, k < 8, k + 1);
    }
    tx.commit();
  }
  ASSERT_EQ(merge_maps({dir / "a.sqlite"}, dir / "merged.sqlite", SaliencyRule{}), 3);
  Database m = Database::open_existing(dir / "merged.sqlite");
  const auto revisited = m.nearest_location(100, 1, 3.0);
  ASSERT_TRUE(revisited);
  EXPECT_NEAR(revisited->t_frame_s, 10.64 + 18.4, 1e-9);  // p_body 0.36 over both passes...
  EXPECT_EQ(revisited->status, sar::db::LocationStatus::confirmed);  // ...but the second pass was sure
  const auto halves = m.nearest_location(0, 0.6, 3.0);
  ASSERT_TRUE(halves);
  EXPECT_NEAR(halves->t_frame_s, 10.0, 1e-9);
  EXPECT_NEAR(halves->t_body_s, 8.0, 1e-9);
  EXPECT_EQ(halves->status, sar::db::LocationStatus::confirmed);
  const auto patches = m.nearest_location(200, 0.6, 3.0);
  ASSERT_TRUE(patches);
  EXPECT_NEAR(patches->t_body_s, 4.0, 1e-9);
  EXPECT_EQ(patches->status, sar::db::LocationStatus::rejected);
}

// A location whose first look confirmed it (the vehicle announced it) and whose later look diluted
// it below the rule stays confirmed onboard, in the file, and in the merged map; one whose look
// never passed the rule is rejected by its whole times.
TEST(Location, ALookThatPassedAloneConfirmsItThroughLaterLooks) {
  const SaliencyRule rule;
  constexpr double kDt = 0.04, kGap_s = 5.0;
  const auto frames = [&](Location& l, double& t, int n, bool body) {
    for (int k = 0; k < n; ++k, t += kDt) {
      l.credit_frame(t, kDt, kGap_s);
      if (body) l.credit_body(kDt);
      l.judge(rule);
    }
  };
  Location l;
  double t = 200.0;
  frames(l, t, 150, true);  // 6 s, all body: passes at 5.04 s
  EXPECT_EQ(l.status, sar::db::LocationStatus::confirmed);
  EXPECT_TRUE(l.look_confirmed);
  t += 220.0;
  frames(l, t, 400, false);  // 16 s, none
  EXPECT_NEAR(l.p_body(), 6.0 / 22.0, 1e-6);
  EXPECT_NEAR(l.look_t_frame_s, 16.0, 1e-6);  // a new look began
  EXPECT_DOUBLE_EQ(l.look_t_body_s, 0.0);
  EXPECT_EQ(l.status, sar::db::LocationStatus::confirmed);

  // Within one look: classified for its first 6 s of 12, it passed the rule from 5.04 s (and was
  // announced); the rest of the look does not take it back.
  Location half;
  t = 0.0;
  frames(half, t, 150, true);
  frames(half, t, 150, false);
  EXPECT_NEAR(half.look_t_frame_s, 12.0, 1e-6);
  EXPECT_EQ(half.status, sar::db::LocationStatus::confirmed);

  // A look that never passed: classified 2 s of its first 4 s in view, then 10 s more in view
  // unclassified after a 4 s gap (the same look): at 5 s it stood at 0.4, rejected.
  Location never;
  t = 0.0;
  frames(never, t, 50, true);
  frames(never, t, 50, false);
  t += 4.0;
  frames(never, t, 250, false);
  EXPECT_FALSE(never.look_confirmed);
  EXPECT_NEAR(never.look_t_frame_s, 14.0, 1e-6);
  EXPECT_EQ(never.status, sar::db::LocationStatus::rejected);

  // A clock that went back (another flight on the same map) starts a new look.
  Location back = never;
  back.credit_frame(1.0, kDt, kGap_s);
  EXPECT_NEAR(back.look_t_frame_s, kDt, 1e-9);

  // Stored, read back and merged: still confirmed; the merged map keeps the verdict, not the look.
  const auto dir = sar::test::scratch_dir("db-looks");
  {
    Database a = Database::open(dir / "a.sqlite", kOrigin);
    l.n_obs = never.n_obs = 10;
    never.east_m = 50.0;
    a.insert_location(l);
    a.insert_location(never);
    const auto stored = a.nearest_location(0, 0, 1.0);
    ASSERT_TRUE(stored);
    EXPECT_TRUE(stored->look_confirmed);
    EXPECT_NEAR(stored->look_t_frame_s, 16.0, 1e-6);
    EXPECT_NEAR(stored->look_last_s, l.look_last_s, 1e-9);
    EXPECT_EQ(stored->status, sar::db::LocationStatus::confirmed);
  }
  ASSERT_EQ(merge_maps({dir / "a.sqlite"}, dir / "merged.sqlite", rule), 2);
  ASSERT_EQ(merge_maps({dir / "merged.sqlite"}, dir / "again.sqlite", rule), 2);
  for (const char* name : {"merged.sqlite", "again.sqlite"}) {
    Database m = Database::open_existing(dir / name);
    const auto body = m.nearest_location(0, 0, 1.0);
    ASSERT_TRUE(body) << name;
    EXPECT_EQ(body->status, sar::db::LocationStatus::confirmed) << name;
    EXPECT_TRUE(body->look_confirmed) << name;
    EXPECT_NEAR(body->p_body(), 6.0 / 22.0, 1e-6) << name;
    const auto diluted = m.nearest_location(0, 50, 1.0);
    ASSERT_TRUE(diluted) << name;
    EXPECT_EQ(diluted->status, sar::db::LocationStatus::rejected) << name;
  }
}

// A tampered look (more body time than frame time in it) is refused naming the file and location.
TEST(Database, ATamperedLookIsRefusedNamingTheFile) {
  const auto dir = sar::test::scratch_dir("db-look-tampered");
  const auto file = dir / "map.sqlite";
  {
    Database a = Database::open(file, kOrigin);
    a.insert_location(at(0, 0, 3, 6.0, 4.0));
  }
  raw_exec(file, "UPDATE locations SET look_t_frame_s = 2.0, look_t_body_s = 3.0");
  try {
    (void)Database::open_existing(file).locations();
    ADD_FAILURE() << "read";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(file.string() + ": location 1: its latest look"), std::string::npos)
        << e.what();
  }
  // A flag neither 0 nor 1 (its CHECK dropped) is not read as true.
  raw_exec(file, "PRAGMA ignore_check_constraints = 1; UPDATE locations SET look_t_frame_s = 0, look_t_body_s = 0, "
                 "look_confirmed = 7");
  try {
    (void)Database::open_existing(file).locations();
    ADD_FAILURE() << "read";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(file.string() + ": column look_confirmed holds '7', not 0 or 1"),
              std::string::npos)
        << e.what();
  }
}

// One body seen by two vehicles, or on two passes, lies where each GPS bias put it: farther apart
// than merge_radius_m, within revisit_merge_radius_m. Two bodies seen together stay two.
TEST(Merge, ABodySeenAtDifferentTimesIsOneBodyTwoSeenTogetherStayTwo) {
  const auto dir = sar::test::scratch_dir("db-merge-revisit");
  {
    Database a = Database::open(dir / "a.sqlite", kOrigin);
    Database::Transaction tx(a);
    a.insert_location(seen(at(0, 0, 200, 8.0, 7.0), 10.0, 20.0));    // a body on pass 1...
    a.insert_location(seen(at(3.4, 2.7, 150, 6.0, 5.0), 200.0, 210.0));  // ...4.3 m off on pass 2
    a.insert_location(seen(at(60, 0, 100, 6.0, 5.0), 30.0, 40.0));   // two bodies 4.5 m apart,
    a.insert_location(seen(at(60, 4.5, 90, 6.0, 5.0), 31.0, 41.0));  // seen together
    tx.commit();
  }
  {
    Database b = Database::open(dir / "b.sqlite", kOrigin);
    Database::Transaction tx(b);
    b.insert_location(seen(at(-2.0, -3.0, 120, 6.0, 4.0), 50.0, 60.0));  // another vehicle, 3.6 m off
    b.insert_location(seen(at(120, 0, 120, 6.0, 4.0), 50.0, 60.0));      // a body only b saw
    tx.commit();
  }
  const auto merged = dir / "merged.sqlite";
  ASSERT_EQ(merge_maps({dir / "a.sqlite", dir / "b.sqlite"}, merged, SaliencyRule{}), 4);
  Database m = Database::open_existing(merged);
  const auto body = m.nearest_location(0, 0, 3.0);
  ASSERT_TRUE(body);
  EXPECT_EQ(body->n_obs, 470);
  EXPECT_NEAR(body->t_frame_s, 8.0 + 6.0 + 6.0, 1e-9);
  ASSERT_TRUE(m.nearest_location(60, 0, 0.5));
  ASSERT_TRUE(m.nearest_location(60, 4.5, 0.5));
  // At the paper's 3 m for every merge, the one body was three.
  SaliencyRule strict;
  strict.revisit_merge_radius_m = strict.merge_radius_m;
  EXPECT_EQ(merge_maps({dir / "a.sqlite", dir / "b.sqlite"}, dir / "strict.sqlite", strict), 6);
}

// The paper world's body6 on routes of the frame inset: vehicle a confirmed it and, 3.2 m off in the
// same frames, rejected warm ground; vehicle b confirmed it 4.3 m from a's body and 3.7 m from a's
// ground. Joining the nearest made the ground a second confirmed body; a look joins its own verdict.
TEST(Merge, AConfirmedLookJoinsAConfirmedBodyBeforeNearerRejectedGround) {
  const auto dir = sar::test::scratch_dir("db-merge-verdict");
  {
    Database a = Database::open(dir / "a.sqlite", kOrigin);
    Database::Transaction tx(a);
    a.insert_location(seen(at(0, 0, 384, 15.2, 15.2), 96.0, 112.0));       // the body
    a.insert_location(seen(at(1.58, 2.80, 364, 15.5, 0.0), 97.5, 113.0));  // warm ground beside it
    tx.commit();
  }
  {
    Database b = Database::open(dir / "b.sqlite", kOrigin);
    Database::Transaction tx(b);
    b.insert_location(seen(at(-1.93, 3.83, 347, 13.9, 13.9), 693.0, 707.0));
    tx.commit();
  }
  const auto merged = dir / "merged.sqlite";
  ASSERT_EQ(merge_maps({dir / "a.sqlite", dir / "b.sqlite"}, merged, SaliencyRule{}), 2);
  Database m = Database::open_existing(merged);
  const auto confirmed = m.locations(sar::db::LocationStatus::confirmed);
  ASSERT_EQ(confirmed.size(), 1u);
  EXPECT_EQ(confirmed[0].n_obs, 384 + 347);
  const auto ground = m.nearest_location(1.58, 2.80, 0.5);
  ASSERT_TRUE(ground);
  EXPECT_EQ(ground->status, sar::db::LocationStatus::rejected);
  EXPECT_EQ(ground->n_obs, 364);
  // A look too short for a verdict (3 s in view) says nothing against the ground or for it: it
  // joins the nearest, here the body 3.4 m off rather than the ground 4.5 m off.
  {
    Database c = Database::open(dir / "c.sqlite", kOrigin);
    Database::Transaction tx(c);
    c.insert_location(seen(at(3.076, -1.448, 60, 3.0, 3.0), 800.0, 803.0));
    tx.commit();
  }
  ASSERT_EQ(merge_maps({dir / "a.sqlite", dir / "c.sqlite"}, dir / "short.sqlite", SaliencyRule{}), 2);
  Database short_look = Database::open_existing(dir / "short.sqlite");
  const auto body = short_look.nearest_location(0, 0, 2.0);
  ASSERT_TRUE(body);
  EXPECT_EQ(body->n_obs, 384 + 60);
  EXPECT_EQ(short_look.nearest_location(1.58, 2.80, 0.5)->n_obs, 364);
}

// The hills world's hill-top body: one vehicle confirmed it on its first pass and, from the other
// side on its second, 3.01 m off, where a few unclassified candidates joined the first location
// too (both in view over one stretch). Classified on looks of its own and never together: one
// body. Two bodies classified in one frame stay two, and so do two classified by turns over one
// look, never in one frame (without observations, seen together: ABodySeenAtDifferentTimes...).
TEST(Merge, ABodyThatMovedBetweenPassesIsOneTwoClassifiedInOneFrameAreTwo) {
  const auto dir = sar::test::scratch_dir("db-merge-moved");
  const auto make = [&](const std::string& name, bool classified_together, int second_frames = 200) {
    Database a = Database::open(dir / name, kOrigin);
    Database::Transaction tx(a);
    const std::int64_t flight = a.add_flight("uav1", "m", 0.0);
    const std::int64_t first = a.insert_location(seen(at(0, 0, 257, 10.28, 6.0), 70.0, 254.0));
    const std::int64_t second = a.insert_location(seen(
        at(-2.97, -0.47, second_frames, 0.04 * second_frames, 6.0), 246.0, 246.0 + 0.04 * second_frames));
    std::int64_t frame_index = 0;
    for (int k = 0; k < 250; ++k) {  // pass 1: the first location, classified in 150 frames
      const double t = 70.0 + 0.04 * k;
      const std::int64_t f = a.add_frame(flight, frame_index++, t, 0.04, 1, 0);
      a.insert_observation(first, f, t, 0, 0, k < 150, k + 1);
    }
    for (int k = 0; k < second_frames; ++k) {  // pass 2: the second, classified in 150; the first seen in 7
      const double t = 246.0 + 0.04 * k;
      const std::int64_t f = a.add_frame(flight, frame_index++, t, 0.04, k % 25 == 0 ? 2 : 1, 0);
      a.insert_observation(second, f, t, -2.97, -0.47, k < 150, k + 1);
      if (k % 25 == 0 && k < 175)
        a.insert_observation(first, f, t, 0, 0, classified_together && k == 50, 251 + k / 25);
    }
    tx.commit();
  };
  make("moved.sqlite", false);
  make("two.sqlite", true);
  make("longer.sqlite", false, 300);  // the second's first classified frames pruned too
  ASSERT_EQ(merge_maps({dir / "moved.sqlite"}, dir / "moved-merged.sqlite", SaliencyRule{}), 1);
  const auto one = Database::open_existing(dir / "moved-merged.sqlite").locations();
  ASSERT_EQ(one.size(), 1u);
  EXPECT_EQ(one[0].status, sar::db::LocationStatus::confirmed);
  EXPECT_EQ(one[0].n_obs, 457);
  ASSERT_EQ(merge_maps({dir / "longer.sqlite"}, dir / "longer-merged.sqlite", SaliencyRule{}), 1);
  ASSERT_EQ(merge_maps({dir / "two.sqlite"}, dir / "two-merged.sqlite", SaliencyRule{}), 2);
  EXPECT_EQ(
      Database::open_existing(dir / "two-merged.sqlite").locations(sar::db::LocationStatus::confirmed).size(),
      2u);
  {
    Database a = Database::open(dir / "turns.sqlite", kOrigin);
    Database::Transaction tx(a);
    const std::int64_t flight = a.add_flight("uav1", "m", 0.0);
    const std::int64_t one = a.insert_location(seen(at(0, 0, 200, 8.0, 4.0), 70.0, 78.0));
    const std::int64_t other = a.insert_location(seen(at(4.0, 0, 200, 8.0, 4.0), 70.0, 78.0));
    for (int k = 0; k < 200; ++k) {  // both seen in every frame, classified by turns
      const double t = 70.0 + 0.04 * k;
      const std::int64_t f = a.add_frame(flight, k, t, 0.04, 2, 0);
      a.insert_observation(one, f, t, 0, 0, k % 2 == 0, k + 1);
      a.insert_observation(other, f, t, 4.0, 0, k % 2 == 1, k + 1);
    }
    tx.commit();
  }
  ASSERT_EQ(merge_maps({dir / "turns.sqlite"}, dir / "turns-merged.sqlite", SaliencyRule{}), 2);
}

// The paper world's seed 7: uav2 confirmed body10 4.5 m from the truth; uav1 had rejected warm
// ground 4.6 m from that, never classified in 21.8 s. Joined, the body's position moved 1.6 m,
// beyond the 5 m a ground team is sent within. A part never classified joins the body's times,
// not its position.
TEST(Merge, APartNeverClassifiedDoesNotMoveTheBody) {
  const auto dir = sar::test::scratch_dir("db-merge-never-classified");
  {
    Database a = Database::open(dir / "a.sqlite", kOrigin);
    Database::Transaction tx(a);
    a.insert_location(seen(at(1.34, 4.51, 193, 21.8, 0.0), 311.0, 333.0));
    tx.commit();
  }
  {
    Database b = Database::open(dir / "b.sqlite", kOrigin);
    Database::Transaction tx(b);
    b.insert_location(seen(at(0, 0, 367, 14.56, 13.76), 478.3, 493.2));
    tx.commit();
  }
  ASSERT_EQ(merge_maps({dir / "a.sqlite", dir / "b.sqlite"}, dir / "merged.sqlite", SaliencyRule{}), 1);
  const auto body = Database::open_existing(dir / "merged.sqlite").locations();
  ASSERT_EQ(body.size(), 1u);
  EXPECT_EQ(body[0].status, sar::db::LocationStatus::confirmed);
  EXPECT_EQ(body[0].n_obs, 193 + 367);
  EXPECT_NEAR(body[0].t_frame_s, 21.8 + 14.56, 1e-9);
  EXPECT_NEAR(body[0].north_m, 0.0, 1e-6);
  EXPECT_NEAR(body[0].east_m, 0.0, 1e-6);
  // Classified now and then but rejected (a stray classification of warm ground) does not move
  // it either; a look that was not rejected (a short one, 4 s) does, by its observations.
  {
    Database c = Database::open(dir / "c.sqlite", kOrigin);
    Database::Transaction tx(c);
    c.insert_location(seen(at(1.34, 4.51, 193, 21.8, 2.0), 311.0, 333.0));
    tx.commit();
  }
  ASSERT_EQ(merge_maps({dir / "c.sqlite", dir / "b.sqlite"}, dir / "stray.sqlite", SaliencyRule{}), 1);
  EXPECT_NEAR(Database::open_existing(dir / "stray.sqlite").locations()[0].east_m, 0.0, 1e-6);
  {
    Database e = Database::open(dir / "e.sqlite", kOrigin);
    Database::Transaction tx(e);
    e.insert_location(seen(at(1.34, 4.51, 100, 4.0, 3.0), 311.0, 315.0));
    tx.commit();
  }
  ASSERT_EQ(merge_maps({dir / "e.sqlite", dir / "b.sqlite"}, dir / "short.sqlite", SaliencyRule{}), 1);
  EXPECT_NEAR(Database::open_existing(dir / "short.sqlite").locations()[0].east_m, 4.51 * 100 / 467, 1e-6);
}

TEST(Export, GeojsonKmlCsv) {
  const auto dir = sar::test::scratch_dir("db-export");
  Database db = Database::open(dir / "map.sqlite", kOrigin);
  Location l = at(10, 20, 1, 6.0, 4.0);
  for (double d : {0.5, -0.5, 0.3}) l.add_observation(10 + d, 20 - d);
  db.insert_location(l);
  const auto all = db.locations();
  const auto gj = nlohmann::json::parse(to_geojson(all, db.frame()));
  ASSERT_EQ(gj["features"].size(), 2u);
  EXPECT_EQ(gj["features"][0]["geometry"]["type"], "Point");
  EXPECT_NEAR(gj["features"][0]["properties"]["p_body"].get<double>(), 4.0 / 6.0, 1e-12);
  EXPECT_EQ(gj["features"][0]["properties"]["observations"], 4);
  EXPECT_GT(gj["features"][0]["properties"]["ellipse95_semi_major_m"].get<double>(), 0.0);
  EXPECT_EQ(gj["features"][1]["geometry"]["type"], "Polygon");
  const auto ring = gj["features"][1]["geometry"]["coordinates"][0];
  EXPECT_EQ(ring.front(), ring.back());
  const std::string kml = to_kml(all, db.frame());
  EXPECT_NE(kml.find("<Placemark>"), std::string::npos);
  EXPECT_NE(kml.find("<Polygon>"), std::string::npos);
  const std::string csv = to_csv(all);
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 2);
  EXPECT_EQ(csv.rfind("id,status,evidence,lat_deg,lon_deg", 0), 0u);
  // RFC 7946: the ellipse counterclockwise, positions to 0.1 m (a body is found to metres).
  double twice_area = 0;
  for (std::size_t i = 0; i + 1 < ring.size(); ++i)
    twice_area += ring[i][0].get<double>() * ring[i + 1][1].get<double>() - ring[i + 1][0].get<double>() * ring[i][1].get<double>();
  EXPECT_GT(twice_area, 0);
  const double lon = gj["features"][0]["geometry"]["coordinates"][0].get<double>();
  EXPECT_EQ(lon, std::round(lon * 1e6) / 1e6);
  EXPECT_NEAR(lon, all[0].lon_deg, 5e-7);
}

TEST(Export, GpxWaypointsAndTracksCursorOnTargetEvents) {
  const auto dir = sar::test::scratch_dir("db-export-gpx");
  Database db = Database::open(dir / "map.sqlite", kOrigin);
  Location l = at(10, 20, 1, 6.0, 4.0);
  for (double d : {0.5, -0.5, 0.3}) l.add_observation(10 + d, 20 - d);
  db.insert_location(l);
  const auto all = db.locations();
  const nlohmann::json routes = nlohmann::json::parse(R"({"type": "FeatureCollection", "features": [
    {"type": "Feature", "properties": {"vehicle": "uav1", "kind": "transit"}, "geometry": {"type": "LineString", "coordinates": [[13.40, 55.70], [13.41, 55.70]]}},
    {"type": "Feature", "properties": {"vehicle": "uav1", "kind": "sweep"}, "geometry": {"type": "LineString", "coordinates": [[13.41, 55.70], [13.41, 55.71]]}},
    {"type": "Feature", "properties": {"vehicle": "uav2", "trip": 1}, "geometry": {"type": "LineString", "coordinates": [[13.40, 55.70], [13.40, 55.72]]}},
    {"type": "Feature", "properties": {"body": 3}, "geometry": {"type": "Point", "coordinates": [13.40, 55.70]}}]})");
  const auto tracks = tracks_of(routes, "scan");
  ASSERT_EQ(tracks.size(), 2u);  // one line per vehicle and trip, its segments joined
  EXPECT_EQ(tracks[0].name, "uav1 scan");
  EXPECT_EQ(tracks[0].points.size(), 3u);
  EXPECT_EQ(tracks[1].name, "uav2 scan trip 1");

  pugi::xml_document gpx;
  ASSERT_TRUE(gpx.load_string(to_gpx(all, tracks).c_str()));
  const pugi::xml_node root = gpx.child("gpx");
  EXPECT_STREQ(root.attribute("version").value(), "1.1");
  EXPECT_STREQ(root.attribute("xmlns").value(), "http://www.topografix.com/GPX/1/1");
  // GPX 1.1's sequence: metadata, then waypoints, then tracks; a waypoint's name before its desc.
  std::vector<std::string> order;
  for (pugi::xml_node c = root.first_child(); c; c = c.next_sibling()) order.push_back(c.name());
  EXPECT_EQ(order, (std::vector<std::string>{"metadata", "wpt", "trk", "trk"}));
  const pugi::xml_node wpt = root.child("wpt");
  EXPECT_NEAR(wpt.attribute("lat").as_double(), all[0].lat_deg, 1e-6);
  EXPECT_NEAR(wpt.attribute("lon").as_double(), all[0].lon_deg, 1e-6);
  EXPECT_STREQ(wpt.child("name").child_value(), ("body " + std::to_string(all[0].id)).c_str());
  EXPECT_EQ(std::string(wpt.first_child().name()), "name");
  const std::string desc = wpt.child("desc").child_value();
  EXPECT_NE(desc.find("p_body 0.67"), std::string::npos) << desc;
  char radius[32];
  std::snprintf(radius, sizeof radius, "95 %% radius %.1f m", all[0].error_ellipse_95().semi_major_m);
  EXPECT_NE(desc.find(radius), std::string::npos) << desc;
  EXPECT_EQ(std::distance(root.child("trk").child("trkseg").children("trkpt").begin(),
                          root.child("trk").child("trkseg").children("trkpt").end()),
            3);

  pugi::xml_document cot;
  ASSERT_TRUE(cot.load_string(to_cot(all[0], "sar-test-body-" + std::to_string(all[0].id), 1'800'000'000.25).c_str()));
  const pugi::xml_node event = cot.child("event");
  EXPECT_STREQ(event.attribute("type").value(), "b-r-f-h-c");
  EXPECT_STREQ(event.attribute("uid").value(), ("sar-test-body-" + std::to_string(all[0].id)).c_str());
  EXPECT_STREQ(event.attribute("time").value(), "2027-01-15T08:00:00.250Z");
  EXPECT_STREQ(event.attribute("stale").value(), "2027-01-15T09:00:00.250Z");
  EXPECT_NEAR(event.child("point").attribute("ce").as_double(), all[0].error_ellipse_95().semi_major_m, 0.05);
  Location once = all[0];
  once.n_obs = 1;  // one observation has no ellipse: the error is unknown, not zero
  ASSERT_TRUE(cot.load_string(to_cot(once, "sar-test-body-1", 0).c_str()));
  EXPECT_STREQ(cot.child("event").child("point").attribute("ce").value(), "9999999.0");
}

}  // namespace
}  // namespace sar::db
