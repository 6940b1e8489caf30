// A telemetry log (flight/video.hpp) and its interpolation.
#include "harness.hpp"

#include <sar/flight/video.hpp>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto file = sar::fuzz::scratch("telemetry.csv", data, size);
  SAR_FUZZ_ONLY_INPUT_ERRORS({
    const auto t = sar::flight::Telemetry::read(file, {});
    sar::flight::FrameRecord r;
    const double a = t.samples().front().t_s, b = t.samples().back().t_s;
    for (double w : {0.0, 0.3, 0.5, 1.0, -1.0, 2.0}) (void)t.state_at(a + w * (b - a), 1.0, r);
  })
  return 0;
}
