// Polygon files: search areas, excluded regions, no-fly zones as GeoJSON, KML or a QGroundControl
// plan (geo/geojson.hpp, geo/polygon_file.hpp).
#include "harness.hpp"

#include <sar/geo/geojson.hpp>
#include <sar/geo/polygon_file.hpp>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const sar::geo::LocalFrame frame({55.703, 13.405, 60.0});
  SAR_FUZZ_ONLY_INPUT_ERRORS({
    const auto features = sar::geo::parse_polygon_features(sar::fuzz::text(data, size), "fuzz.geojson", frame);
    for (const auto& f : features) (void)f.geometry.dump();
    const sar::geo::SearchAreaPolygons area = sar::geo::search_area_of(features, "fuzz.geojson");
    (void)sar::geo::kml_of({{"area", "", area.area}}, frame, "fuzz");
  })
  return 0;
}
