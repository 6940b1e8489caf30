// Camera calibration YAML (geo/camera.hpp, OpenCV's FileStorage behind it).
#include "harness.hpp"

#include <sar/geo/camera.hpp>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto file = sar::fuzz::scratch("camera.yaml", data, size);
  SAR_FUZZ_ONLY_INPUT_ERRORS({
    const sar::geo::Camera c = sar::geo::Camera::load_yaml(file);
    (void)c.ray_optical({0.5 * c.width_px(), 0.5 * c.height_px()});
  })
  return 0;
}
