// A detector for the host's fault tests: throws on one chosen call, or fails every call, and
// otherwise accepts every frame without looking at it. Config: throw_on_call (1-based, 0 = never),
// fail_always; the executive's own keys are ignored.
#include <sar/plugin_sdk.hpp>

#include <nlohmann/json.hpp>

#include <stdexcept>

namespace {

class FaultyDetector {
 public:
  FaultyDetector(const std::string& config, sar::plugin::EventSink) {
    const auto j = nlohmann::json::parse(config);
    throw_on_call_ = j.value("throw_on_call", 0);
    fail_always_ = j.value("fail_always", false);
  }
  void process(const sar_frame&, sar_frame_result&) {
    ++calls_;
    if (fail_always_) throw std::runtime_error("faulty_detector: failing every frame");
    if (calls_ == throw_on_call_) throw std::runtime_error("faulty_detector: thrown on call " + std::to_string(calls_));
  }
  void finish() {}

 private:
  int throw_on_call_ = 0, calls_ = 0;
  bool fail_always_ = false;
};

const sar_plugin_descriptor kDescriptor = {SAR_PLUGIN_ABI_VERSION, sizeof(sar_plugin_descriptor), "faulty_detector",
                                           SAR_PLUGIN_DETECTOR, sar::plugin::detector_table<FaultyDetector>(), nullptr};

}  // namespace

SAR_PLUGIN_DEFINE_ENTRY(kDescriptor)
