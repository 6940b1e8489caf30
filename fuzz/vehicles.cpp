// vehicles.json (planning/plan_files.hpp).
#include "harness.hpp"

#include <sar/geo/json_node.hpp>
#include <sar/planning/plan_files.hpp>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  SAR_FUZZ_ONLY_INPUT_ERRORS({
    const nlohmann::json doc = sar::geo::parse_json(sar::fuzz::text(data, size), "vehicles.json");
    (void)sar::planning::parse_vehicles(doc, "vehicles.json");
  })
  return 0;
}
