// Mission JSON (executive/src/mission.hpp): parse and validate the whole document.
#include "../executive/src/mission.hpp"
#include "harness.hpp"

#include <sar/geo/json_node.hpp>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  SAR_FUZZ_ONLY_INPUT_ERRORS({
    const nlohmann::json doc = sar::geo::parse_json(sar::fuzz::text(data, size), "fuzz.json");
    const auto m = sar::executive::parse_mission(doc, "fuzz.json", SAR_SOURCE_DIR "/data/missions");
    (void)m.area_geojson.dump();  // what a run writes out again
  })
  return 0;
}
