// World JSON (sim/world.hpp).
#include "harness.hpp"

#include <sar/geo/json_node.hpp>
#include <sar/sim/world.hpp>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  SAR_FUZZ_ONLY_INPUT_ERRORS({
    const nlohmann::json doc = sar::geo::parse_json(sar::fuzz::text(data, size), "fuzz.json");
    (void)sar::sim::parse_world(doc, "fuzz.json", "/nonexistent");
  })
  return 0;
}
