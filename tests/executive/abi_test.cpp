// The plugin boundary grows without breaking: plugins built against the frozen ABI-1 header load
// and fly in this host, alone and beside today's plugins; a plugin reached through a link into a
// folder others can write is refused.
#include "run_sar.hpp"
#include "small_mission.hpp"
#include "test_data.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <sys/stat.h>

#include <algorithm>
#include <fstream>

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using sar::test::CommandResult;
using sar::test::sar_run;
using sar::test::SmallMission;

TEST(AbiOne, PlatformAndDetectorBuiltAgainstTheFrozenHeaderFly) {
  SmallMission m("abi1-both");
  m.use_test_plugins();
  m.doc["platform"] = {{"plugin", "abi1_platform"}};
  m.doc["detector"] = {{"plugin", "abi1_detector"}};
  m.doc.erase("delivery");
  const CommandResult r = m.run();
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json rep = m.report();
  EXPECT_EQ(rep["frames_processed"], 40);  // every frame the ABI-1 platform served, through the ABI-1 detector
  EXPECT_EQ(rep["frames_dropped"], 0);
  EXPECT_FALSE(rep.contains("true_positives"));  // it knows no bodies
  EXPECT_FALSE(rep["scan"].is_null());  // an ABI-1 platform says nothing of itself: it flies routes
}

TEST(AbiOne, AnAbiOnePlatformFeedsTodaysDetector) {
  // body_detector reads the ABI-2 frame: the gimbal fields the old platform never wrote must be
  // the host's defaults (no gimbal), or every frame would be refused as an invalid pose.
  SmallMission m("abi1-platform");
  m.use_test_plugins();
  m.doc["platform"] = {{"plugin", "abi1_platform"}};
  m.doc.erase("delivery");
  const CommandResult r = m.run();
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json rep = m.report();
  EXPECT_EQ(rep["frames_processed"], 40);
  EXPECT_EQ(rep["frames_dropped"], 0) << rep["vehicles"][0]["drop_reasons"].dump();
  EXPECT_EQ(rep["bodies_confirmed"], 0);  // a flat grey image holds none
}

// plugin_api.h: next_frame concurrently for different vehicles, never twice at once for one, and
// no other call beside a next_frame. The contract platform sees every overlap the host allows.
TEST(PluginHost, KeepsThePlatformThreadingContract) {
  SmallMission m("platform-contract");
  m.use_test_plugins();
  // An area of several lines, so that the planner flies all three (it flies no more vehicles than
  // one vehicle's lines: the small area's two would leave uav3 on the ground).
  m.doc["search_area"]["coordinates"] = sar::test::ring({{0, 0}, {0, 100}, {100, 100}, {100, 0}});
  for (const char* id : {"uav2", "uav3"}) {
    json v = m.doc["vehicles"][0];
    v["id"] = id;
    m.doc["vehicles"].push_back(v);
  }
  const fs::path seen = m.dir / "contract.json";
  m.doc["platform"] = {{"plugin", "contract_platform"}, {"config", {{"report", seen.string()}}}};
  m.doc.erase("delivery");
  const CommandResult r = m.run();
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(m.report()["frames_processed"], 3 * 60);
  // Three vehicles copied with one home take off there together: the operator is told, per pair.
  const std::string shared =
      "vehicles uav1 and uav3: homes 0 m apart: they take off, climb and land there at the same moment";
  EXPECT_NE(r.output.find("warning: " + shared), std::string::npos) << r.output;
  const json notes = m.report()["notes"];
  EXPECT_EQ(std::count_if(notes.begin(), notes.end(),
                          [](const json& n) {
                            return n.get<std::string>().find(": homes 0 m apart") != std::string::npos;
                          }),
            3)
      << notes.dump();
  std::ifstream in(seen);
  const json c = json::parse(in);
  EXPECT_TRUE(c["violations"].empty()) << c.dump();
  EXPECT_GE(c["max_next_frames_running"], 2) << "the three vehicles were never asked at once";
  EXPECT_GE(c["other_calls"], 3 + 1);  // add_vehicle for each, and info
}

TEST(PluginHost, APlatformWhoseClockStopsLosesTheVehicleNotTheRun) {
  SmallMission m("platform-stuck");
  m.use_test_plugins();
  m.doc["platform"] = {{"plugin", "contract_platform"},
                       {"config", {{"report", (m.dir / "contract.json").string()}, {"mode", "stuck"}}}};
  m.doc.erase("delivery");
  const CommandResult r = m.run();  // returns: the host gives the vehicle up instead of spinning
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json v = m.report()["vehicles"][0];
  EXPECT_EQ(v["platform"], "failed");
  EXPECT_NE(v["platform_failure"].get<std::string>().find("contract_platform: stuck"), std::string::npos) << v.dump();
  EXPECT_EQ(v["frames_processed"], 0);
}

TEST(PluginHost, ALinkIntoAFolderOthersCanWriteIsRefused) {
  // A trusted folder holding a link to a copy of a good plugin in a world-writable folder.
  const fs::path base = sar::test::scratch_dir("plugin-links");
  const fs::path open = base / "open", trusted = base / "trusted";
  fs::create_directories(open);
  fs::create_directories(trusted);
  ASSERT_EQ(::chmod(open.c_str(), 0777), 0);
  fs::copy_file(fs::path(SAR_TEST_PLUGIN_DIR) / "abi1_detector.so", open / "abi1_detector.so");
  fs::create_symlink(open / "abi1_detector.so", trusted / "abi1_detector.so");
  SmallMission m("plugin-links");
  m.doc["plugin_dirs"] = {trusted.string(), SAR_PLUGIN_DIR};
  m.doc["detector"] = {{"plugin", "abi1_detector"}};
  const CommandResult r = m.run();
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("writable by every user"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find(open.string()), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(m.dir / "out"));
  fs::remove_all(base);
}

}  // namespace
