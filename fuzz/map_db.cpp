// A map database that is corrupted, tampered or from a future schema (db/database.hpp): opened,
// read, exported and merged.
#include "harness.hpp"

#include <sar/db/database.hpp>
#include <sar/db/export.hpp>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto file = sar::fuzz::scratch("map.sqlite", data, size);
  const auto merged = file.parent_path() / "merged.sqlite";
  std::filesystem::remove(merged);
  SAR_FUZZ_ONLY_INPUT_ERRORS({
    const sar::db::Database map = sar::db::Database::open_existing(file, {.background_checkpoint = false, .read_only = true});
    const auto all = map.locations();
    (void)sar::db::to_geojson(all, map.frame());
    (void)sar::db::to_csv(all);
    (void)map.is_excluded(1.0, 2.0);
    sar::db::merge_maps({file}, merged, {});
  })
  return 0;
}
