// Crash safety and concurrent readers: a writer killed with SIGKILL at random moments leaves a
// database that opens, passes integrity_check and holds every frame whose commit returned, whole;
// a second process reads while the writer writes without errors or torn reads.
#include <sar/db/database.hpp>
#include <sar/detection/saliency.hpp>

#include "test_data.hpp"

#include <gtest/gtest.h>
#include <sqlite3.h>

#include <chrono>
#include <csignal>
#include <fcntl.h>
#include <random>
#include <set>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>

namespace sar::db {
namespace {

const geo::Geodetic kOrigin{55.7, 13.4, 60.0};

geo::Polygon square(double half_m) {
  return geo::make_polygon({{-half_m, -half_m}, {half_m, -half_m}, {half_m, half_m}, {-half_m, half_m}});
}

// Writes frames forever, reporting each committed frame id on `fd`. Runs in a child process.
[[noreturn]] void write_frames(const std::filesystem::path& file, int fd, unsigned seed) {
  try {
    Database db = Database::open_existing(file);
    const std::int64_t flight = db.add_flight("uav1", "crash", 0);
    detection::SaliencyMap map(db, flight);
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> pos(-40, 40);
    const geo::Polygon footprint = square(50);
    for (int k = 0;; ++k) {
      std::vector<detection::SaliencyObservation> obs;
      for (int i = 0; i < 5; ++i) obs.push_back({pos(rng), pos(rng), i % 2 == 0});
      const auto u = map.update(k * 0.04, footprint, obs);
      if (write(fd, &u.frame_id, sizeof u.frame_id) != sizeof u.frame_id) _exit(3);
    }
  } catch (...) {
    _exit(2);
  }
}

TEST(CrashSafety, SigkillAtRandomMoments50Times) {
  const auto dir = sar::test::scratch_dir("crash");
  const auto file = dir / "map.sqlite";
  {
    Database db = Database::open(file, kOrigin);
    // Keep every observation so that each frame can be checked whole.
    (void)db.query_int("UPDATE map_settings SET value = '1000000' WHERE key = 'observations_per_location'");
  }
  std::set<std::int64_t> committed;
  std::mt19937 rng(42);
  std::uniform_int_distribution<int> start_ms(5, 80), commits_first(1, 10), then_ms(0, 5);
  for (int round = 0; round < 50; ++round) {
    int fds[2];
    ASSERT_EQ(pipe(fds), 0);
    const pid_t child = fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      close(fds[0]);
      write_frames(file, fds[1], 1000u + round);
    }
    close(fds[1]);
    std::int64_t id = 0;
    // Four kills in five land while frames are being written: after the writer has reported 1-10
    // commits, whatever the build's speed (in an ASan build its start alone took most of a fixed
    // 5-80 ms, and 50 rounds wrote 19 frames). Every fifth lands 5-80 ms after the fork, often
    // while the writer is still opening the map.
    if (round % 5 == 0) {
      std::this_thread::sleep_for(std::chrono::milliseconds(start_ms(rng)));
    } else {
      for (int k = commits_first(rng); k > 0 && read(fds[0], &id, sizeof id) == sizeof id; --k) committed.insert(id);
      std::this_thread::sleep_for(std::chrono::milliseconds(then_ms(rng)));
    }
    kill(child, SIGKILL);
    int status = 0;
    waitpid(child, &status, 0);
    ASSERT_TRUE(WIFSIGNALED(status)) << "writer exited by itself with " << WEXITSTATUS(status);
    while (read(fds[0], &id, sizeof id) == sizeof id) committed.insert(id);
    close(fds[0]);

    Database db = Database::open_existing(file);
    ASSERT_EQ(db.query_text("PRAGMA integrity_check"), "ok") << "round " << round;
    for (const std::int64_t f : committed)
      ASSERT_EQ(db.query_int("SELECT count(*) FROM frames WHERE id = " + std::to_string(f)), 1)
          << "committed frame " << f << " lost in round " << round;
    // No partial frame: every stored frame holds exactly the observations it says it wrote.
    ASSERT_EQ(db.query_int("SELECT count(*) FROM frames f WHERE f.candidates != (SELECT count(*) FROM observations o "
                           "WHERE o.frame_id = f.id)"),
              0)
        << "round " << round;
    // At most the one frame in flight when killed committed without being reported.
    ASSERT_LE(db.count_rows("frames"), static_cast<std::int64_t>(committed.size()) + round + 1);
  }
}

TEST(ConcurrentReader, ReadsWhileTheWriterWritesWithoutTornReads) {
  const auto dir = sar::test::scratch_dir("reader");
  const auto file = dir / "map.sqlite";
  {
    Database db = Database::open(file, kOrigin);
    (void)db.query_int("UPDATE map_settings SET value = '1000000' WHERE key = 'observations_per_location'");
  }
  const pid_t reader = fork();
  ASSERT_GE(reader, 0);
  if (reader == 0) {
    // As an operator's sqlite3 shell would: plain SQLite, read transactions, no help from sar.
    // A fixed number of reads, not a fixed time, so a loaded machine cannot make it fail.
    sqlite3* h = nullptr;
    if (sqlite3_open_v2(file.c_str(), &h, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK) _exit(10);
    sqlite3_busy_timeout(h, 5000);
    std::set<std::int64_t> states_seen;
    for (int reads = 0; reads < 300 || states_seen.size() < 10; ++reads) {
      if (reads > 100000) _exit(14);  // the writer never got going
      sqlite3_stmt* s = nullptr;
      // In one statement (one read transaction): the frames' claimed observations against the
      // observations actually there. A torn read would see them differ.
      if (sqlite3_prepare_v2(h,
                             "SELECT (SELECT coalesce(sum(candidates), 0) FROM frames), (SELECT count(*) FROM "
                             "observations)",
                             -1, &s, nullptr) != SQLITE_OK)
        _exit(11);
      if (sqlite3_step(s) != SQLITE_ROW) _exit(12);
      if (sqlite3_column_int64(s, 0) != sqlite3_column_int64(s, 1)) _exit(13);
      states_seen.insert(sqlite3_column_int64(s, 1));
      sqlite3_finalize(s);
    }
    sqlite3_close(h);
    _exit(0);
  }
  Database db = Database::open_existing(file);
  detection::SaliencyMap map(db, db.add_flight("uav1", "reader", 0));
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> pos(-40, 40);
  int frames = 0, status = 0;
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  // Write until the reader is done with its reads.
  while (waitpid(reader, &status, WNOHANG) == 0) {
    ASSERT_LT(std::chrono::steady_clock::now(), give_up) << "reader still running after 60 s";
    std::vector<detection::SaliencyObservation> obs;
    for (int i = 0; i < 5; ++i) obs.push_back({pos(rng), pos(rng), true});
    map.update(frames++ * 0.04, square(50), obs);
  }
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0) << "reader failed (10 open, 11 prepare, 12 step, 13 torn read, 14 no writes seen)";
  EXPECT_GE(frames, 10);
}

}  // namespace
}  // namespace sar::db
