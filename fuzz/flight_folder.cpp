// A recorded flight folder (flight/flight.hpp): the input is flight.json and frames.csv, split at
// the first NUL byte; both are read and every frame prepared.
#include "harness.hpp"

#include <sar/flight/source.hpp>

#include <algorithm>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto split = std::find(data, data + size, uint8_t{0});
  const auto json = sar::fuzz::scratch("flight.json", data, static_cast<size_t>(split - data));
  static const bool camera = [&] {  // the calibration the seeds name
    std::filesystem::copy_file(SAR_SOURCE_DIR "/data/cameras/pal-50deg.yaml", json.parent_path() / "thermal.yaml",
                               std::filesystem::copy_options::overwrite_existing);
    return true;
  }();
  (void)camera;
  const size_t rest = split == data + size ? 0 : static_cast<size_t>(data + size - split - 1);
  (void)sar::fuzz::scratch("frames.csv", split == data + size ? data : split + 1, rest);
  SAR_FUZZ_ONLY_INPUT_ERRORS({
    sar::flight::FrameSource source(sar::flight::read_flight_folder(json.parent_path()));
    for (int k = 0; k < 4 && source.next(); ++k) {
    }
  })
  return 0;
}
