// GeoJSON polygons: search areas, excluded regions, no-fly zones (geo/geojson.hpp).
#include "harness.hpp"

#include <sar/geo/geojson.hpp>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const sar::geo::LocalFrame frame({55.703, 13.405, 60.0});
  SAR_FUZZ_ONLY_INPUT_ERRORS({
    for (const auto& f : sar::geo::parse_polygon_features(sar::fuzz::text(data, size), "fuzz.geojson", frame))
      (void)f.geometry.dump();
  })
  return 0;
}
