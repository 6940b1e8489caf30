// A thermal region model file (detection/region_model.hpp): XGBoost's model bytes, checked before
// XGBoost reads them, then a row scored.
#include "harness.hpp"

#include <sar/detection/region_model.hpp>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto file = sar::fuzz::scratch("model.ubj", data, size);
  SAR_FUZZ_ONLY_INPUT_ERRORS({
    const auto model = sar::detection::RegionModel::load(file);
    (void)model.score(cv::Mat::zeros(1, sar::detection::region_feature_count(), CV_32F));
  })
  return 0;
}
