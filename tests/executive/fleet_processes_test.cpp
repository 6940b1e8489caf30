// The fleet as processes (docs/fleet.md): `sar mission run --processes` finds what the
// single-process run finds, to the centimetre; a vehicle killed mid-flight is lost, and restarted
// with --resume it comes back without a body lost or counted twice. Every process a test starts
// is killed when the test ends, whatever happens.
#include <sar/db/database.hpp>

#include <gtest/gtest.h>
#include <sqlite3.h>

#include "small_mission.hpp"

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <set>
#include <sstream>
#include <thread>

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using sar::test::SmallMission;

// Two helicopters over the small search, each with half of it.
void add_second_vehicle(SmallMission& s) {
  nlohmann::json v = s.doc["vehicles"][0];
  v["id"] = "uav2";
  nlohmann::json home = sar::test::lat_lon(-6, 36);
  home["alt_m"] = sar::test::kOrigin.alt_m;
  v["home"] = home;
  s.doc["vehicles"].push_back(v);
  sar::test::write(s.mission, s.doc);
}

struct Body {
  double north_m, east_m;
};
std::vector<Body> bodies_of(const fs::path& merged) {
  std::vector<Body> out;
  for (const auto& l : sar::db::Database::open_existing(merged, {.read_only = true}).locations(sar::db::LocationStatus::confirmed))
    out.push_back({l.north_m, l.east_m});
  return out;
}

// A `sar` process in the background; killed (SIGKILL) when it goes out of scope.
class Process {
 public:
  explicit Process(const std::vector<std::string>& args, const fs::path& log) {
    std::vector<char*> argv;
    static const std::string binary = SAR_BINARY;
    argv.push_back(const_cast<char*>(binary.c_str()));
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    pid_ = ::fork();
    if (pid_ == 0) {
      if (!std::freopen(log.c_str(), "w", stdout) || !std::freopen(log.c_str(), "a", stderr)) ::_exit(126);
      ::execv(argv[0], argv.data());
      ::_exit(127);
    }
  }
  ~Process() { kill(); }
  Process(const Process&) = delete;
  Process& operator=(const Process&) = delete;
  void kill() {
    if (pid_ <= 0) return;
    ::kill(pid_, SIGKILL);
    ::waitpid(pid_, nullptr, 0);
    pid_ = -1;
  }
  /// The exit code once ended within timeout_s, else -1.
  int wait(double timeout_s) {
    const auto t0 = Clock::now();
    while (pid_ > 0 && std::chrono::duration<double>(Clock::now() - t0).count() < timeout_s) {
      int status = 0;
      if (::waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    return -1;
  }

 private:
  pid_t pid_ = -1;
};

std::string text_of(const fs::path& file) {
  std::ifstream in(file);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

bool wait_for(const std::function<bool()>& done, double timeout_s) {
  const auto t0 = Clock::now();
  while (!done()) {
    if (std::chrono::duration<double>(Clock::now() - t0).count() > timeout_s) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return true;
}

TEST(Processes, FindWhatTheSingleProcessRunFinds) {
  SmallMission s("processes-equal");
  add_second_vehicle(s);
  const auto single = sar::test::sar_run("mission run " + s.mission.string() + " --out " + (s.dir / "single").string() +
                                         " --quiet --seed 5");
  ASSERT_EQ(single.exit_code, 0) << single.output;
  const auto fleet = sar::test::sar_run("mission run " + s.mission.string() + " --out " + (s.dir / "fleet").string() +
                                        " --quiet --seed 5 --processes");
  ASSERT_EQ(fleet.exit_code, 0) << fleet.output;
  const auto a = bodies_of(s.dir / "single" / "merged.sqlite"), b = bodies_of(s.dir / "fleet" / "merged.sqlite");
  ASSERT_EQ(a.size(), 2u);  // the small world's two persons
  ASSERT_EQ(b.size(), a.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_NEAR(a[i].north_m, b[i].north_m, 0.01);
    EXPECT_NEAR(a[i].east_m, b[i].east_m, 0.01);
  }
  const nlohmann::json report = s.report("fleet");
  EXPECT_EQ(report["command"], "mission run --processes");
  EXPECT_EQ(report["true_positives"], 2);
  EXPECT_EQ(report["false_positives"], 0);
  for (const char* id : {"uav1", "uav2"}) {
    EXPECT_EQ(report["fleet"]["vehicles"][id]["landed"], true) << id;
    EXPECT_EQ(report["fleet"]["vehicles"][id]["times_lost"], 0) << id;
  }
  EXPECT_EQ(report["fleet"]["samples_refused"], 0);
  // The single process flies each vehicle in a thread at its own pace; its log ends in time order.
  std::ifstream log(s.dir / "single" / "mission.log");
  double last_s = -1;
  std::set<std::string> who;
  for (std::string line; std::getline(log, line);) {
    ASSERT_EQ(line.rfind("[t=", 0), 0u) << line;
    const double t_s = std::stod(line.substr(3));
    EXPECT_GE(t_s, last_s) << line;
    last_s = t_s;
    who.insert(line.substr(line.find("] ") + 2, 4));
  }
  EXPECT_TRUE(who.count("uav1") && who.count("uav2"));
  // Each vehicle flew in its own process, with its own onboard map; DDS stayed on loopback.
  EXPECT_TRUE(fs::exists(s.dir / "fleet" / "vehicles" / "uav1" / "saliency-uav1.sqlite"));
  EXPECT_TRUE(fs::exists(s.dir / "fleet" / "vehicles" / "uav2" / "saliency-uav2.sqlite"));
  // Each vehicle kept the bodies the other confirmed, as the other's: in its map, not counted.
  long peers = 0;
  for (const char* id : {"uav1", "uav2"}) {
    const auto onboard = sar::db::Database::open_existing(
        s.dir / "fleet" / "vehicles" / id / ("saliency-" + std::string(id) + ".sqlite"), {.read_only = true});
    for (const auto& p : onboard.peer_bodies()) {
      EXPECT_NE(p.vehicle_id, id);
      ++peers;
    }
  }
  EXPECT_GE(peers, 1);
  const std::string config = text_of(s.dir / "fleet" / "vehicles" / "cyclonedds.xml");
  EXPECT_NE(config.find("<AllowMulticast>false</AllowMulticast>"), std::string::npos);
  EXPECT_NE(config.find("<Peer address=\"127.0.0.1\"/>"), std::string::npos);
  fs::remove_all(s.dir);
}

TEST(Processes, AKilledVehicleIsLostAndRestartedResumesItsMap) {
  SmallMission s("processes-kill");
  add_second_vehicle(s);
  const std::string partition = "kill-test-" + std::to_string(::getpid());
  const std::vector<std::string> dds = {"--partition", partition, "--seed", "5"};
  const auto args = [&](std::vector<std::string> a) {
    a.insert(a.end(), dds.begin(), dds.end());
    return a;
  };
  const fs::path ground_out = s.dir / "ground", v1 = s.dir / "uav1", v2 = s.dir / "uav2";
  Process ground(args({"ground", "run", s.mission.string(), "--out", ground_out.string(), "--quiet"}), s.dir / "ground.log");
  // On the mission clock in real time, so that the kill lands mid-flight.
  Process uav1(args({"vehicle", "run", s.mission.string(), "--vehicle", "uav1", "--out", v1.string(), "--quiet", "--realtime"}),
               s.dir / "uav1.log");
  auto uav2 = std::make_unique<Process>(
      args({"vehicle", "run", s.mission.string(), "--vehicle", "uav2", "--out", v2.string(), "--quiet", "--realtime"}),
      s.dir / "uav2.log");
  // Killed once its onboard map holds something the ground has.
  ASSERT_TRUE(wait_for(
      [&] {
        try {
          return sar::db::Database::open_existing(v2 / "saliency-uav2.sqlite", {.read_only = true}).count_rows("locations") > 0;
        } catch (const std::exception&) {
          return false;
        }
      },
      120))
      << text_of(s.dir / "uav2.log");
  std::this_thread::sleep_for(std::chrono::seconds(2));
  uav2->kill();
  ASSERT_TRUE(wait_for([&] { return text_of(ground_out / "mission.log").find("uav2: LOST") != std::string::npos; }, 15))
      << text_of(ground_out / "mission.log");
  Process restarted(args({"vehicle", "run", s.mission.string(), "--vehicle", "uav2", "--out", v2.string(), "--quiet",
                          "--realtime", "--resume"}),
                    s.dir / "uav2-restarted.log");
  ASSERT_EQ(ground.wait(300), 0) << text_of(ground_out / "mission.log");
  EXPECT_EQ(restarted.wait(30), 0) << text_of(s.dir / "uav2-restarted.log");
  EXPECT_EQ(uav1.wait(30), 0) << text_of(s.dir / "uav1.log");
  const std::string log = text_of(ground_out / "mission.log");
  EXPECT_NE(log.find("uav2: heard again (restarted)"), std::string::npos) << log;
  const nlohmann::json report = s.report("ground");
  EXPECT_EQ(report["fleet"]["vehicles"]["uav2"]["times_lost"], 1);
  EXPECT_EQ(report["fleet"]["vehicles"]["uav2"]["landed"], true);
  EXPECT_EQ(report["fleet"]["vehicles"]["uav1"]["times_lost"], 0);
  // Neither lost nor counted twice: the two persons, once each.
  EXPECT_EQ(report["bodies_confirmed"], 2);
  EXPECT_EQ(report["true_positives"], 2);
  EXPECT_EQ(report["false_positives"], 0);
  fs::remove_all(s.dir);
}

TEST(Processes, BadFleetOptionsAreRefusedBeforeAnythingFlies) {
  SmallMission s("processes-refused");
  add_second_vehicle(s);
  const std::string vehicle = "vehicle run " + s.mission.string() + " --vehicle uav1 --quiet --linger 1 --out ";
  // A configuration without this domain: Cyclone would fall back to every interface.
  const fs::path config = s.dir / "other-domain.xml";
  std::ofstream(config) << "<CycloneDDS><Domain Id=\"5\"><General><AllowMulticast>false</AllowMulticast></General></Domain></CycloneDDS>";
  auto r = sar::test::sar_run(vehicle + (s.dir / "a").string() + " --dds-config " + config.string());
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("no <Domain Id=\"any\"> nor Id=\"0\""), std::string::npos) << r.output;
  // Octal-looking domains are not taken as octal.
  r = sar::test::sar_run(vehicle + (s.dir / "b").string() + " --domain 010");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  r = sar::test::sar_run(vehicle + (s.dir / "c").string() + " --partition ''");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  // --resume on another vehicle's map.
  fs::create_directories(s.dir / "d");
  sar::db::Database::open(s.dir / "d" / "saliency-uav1.sqlite", sar::test::kOrigin).add_flight("uav2", "x", 0.0);
  r = sar::test::sar_run(vehicle + (s.dir / "d").string() + " --resume");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("is the map of 'uav2', not of 'uav1'"), std::string::npos) << r.output;
  // --resume on a tampered map (a body seen longer than its frames): refused before a flight is
  // added to it, not an abort in flight with the map changed.
  fs::create_directories(s.dir / "t");
  {
    auto map = sar::db::Database::open(s.dir / "t" / "saliency-uav1.sqlite", sar::test::kOrigin);
    const auto flight = map.add_flight("uav1", "x", 0.0);
    const auto frame = map.add_frame(flight, 1, 1, 1, 1, 0);
    sar::db::Location l;
    l.n_obs = 1, l.t_frame_s = 6, l.t_body_s = 4;
    map.insert_observation(map.insert_location(l), frame, 1, 0, 0, true, 1);
  }
  sqlite3* h = nullptr;
  ASSERT_EQ(sqlite3_open((s.dir / "t" / "saliency-uav1.sqlite").c_str(), &h), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(h, "PRAGMA ignore_check_constraints = 1; UPDATE locations SET t_body_s = 100",
                         nullptr, nullptr, nullptr),
            SQLITE_OK);
  sqlite3_close(h);
  r = sar::test::sar_run(vehicle + (s.dir / "t").string() + " --resume");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("saliency-uav1.sqlite: location 1: its times or counts break the map's invariants"),
            std::string::npos)
      << r.output;
  EXPECT_EQ(sar::db::Database::open_existing(s.dir / "t" / "saliency-uav1.sqlite", {.read_only = true})
                .count_rows("flights"),
            1);
  // An id a fleet cannot carry, refused before the flight.
  s.doc["vehicles"][1]["id"] = std::string(40, 'u');
  sar::test::write(s.mission, s.doc);
  r = sar::test::sar_run("mission run " + s.mission.string() + " --out " + (s.dir / "e").string() + " --processes --quiet");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("a fleet's vehicle ids are 1 to 32"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(s.dir / "e" / "report.json"));
  fs::remove_all(s.dir);
}

}  // namespace
