// A DJI still's metadata (flight/dji.hpp: Exiv2 reads the XMP and EXIF).
#include "harness.hpp"

#include <sar/flight/dji.hpp>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto file = sar::fuzz::scratch("DJI_0001_T.JPG", data, size);
  SAR_FUZZ_ONLY_INPUT_ERRORS({
    const sar::flight::DjiStill s = sar::flight::read_dji_still(file);
    (void)sar::flight::camera_from_exif(s);
  })
  return 0;
}
