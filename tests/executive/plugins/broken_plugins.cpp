// Plugins that break the ABI, one per build (BROKEN_KIND): a wrong ABI version, a null function
// pointer, no entry symbol at all.
#include <sar/plugin_api.h>

namespace {

#if BROKEN_KIND == 1 || BROKEN_KIND == 2
sar_status create(const char*, sar_event_sink, void*, void**, char*, size_t) { return SAR_ERROR; }
void destroy(void*) {}
[[maybe_unused]] sar_status process(void*, const sar_frame*, sar_frame_result*, char*, size_t) { return SAR_OK; }
sar_status finish(void*, char*, size_t) { return SAR_OK; }
#endif

#if BROKEN_KIND == 1
const sar_detector_api kApi = {sizeof(sar_detector_api), create, destroy, process, finish};
const sar_plugin_descriptor kDescriptor = {999u, sizeof(sar_plugin_descriptor), "bad_version", SAR_PLUGIN_DETECTOR,
                                           &kApi, nullptr};
#elif BROKEN_KIND == 2
const sar_detector_api kApi = {sizeof(sar_detector_api), create, destroy, nullptr, finish};
const sar_plugin_descriptor kDescriptor = {SAR_PLUGIN_ABI_VERSION, sizeof(sar_plugin_descriptor), "null_function",
                                           SAR_PLUGIN_DETECTOR, &kApi, nullptr};
#endif

}  // namespace

#if BROKEN_KIND == 1 || BROKEN_KIND == 2
extern "C" __attribute__((visibility("default"))) const sar_plugin_descriptor* sar_plugin_entry(uint32_t) {
  return &kDescriptor;
}
#else
extern "C" __attribute__((visibility("default"))) int not_the_entry() { return 1; }
#endif
