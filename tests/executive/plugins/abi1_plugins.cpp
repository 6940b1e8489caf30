// A platform and a detector written against the frozen ABI-1 header (abi1/sar/plugin_api.h), as a
// plugin built before ABI 2 was: no SDK, the tables and structs of version 1 only. The platform
// flies each vehicle for ABI1_FRAMES frames of a flat grey image of its thermal camera's size, at
// a known state; the detector checks each frame it gets against that state.
#include <sar/plugin_api.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#if SAR_PLUGIN_ABI_VERSION != 1
#error "built against the wrong header: this plugin must see the frozen ABI-1 plugin_api.h"
#endif

namespace {

void say(char* message, size_t size, const char* text) {
  if (message && size) std::snprintf(message, size, "%s", text);
}

#if ABI1_KIND == 1  // the platform
constexpr int kFrames = 40;

struct Vehicle {
  int width = 0, height = 0, next = 0;
  double north = 0, east = 0, down = 0;
  std::vector<uint8_t> pixels;
};
struct Platform {
  std::vector<Vehicle> vehicles;
};

// The image size from an OpenCV calibration YAML (image_width: N, image_height: N).
int yaml_int(const char* file, const char* key) {
  std::ifstream in(file);
  for (std::string line; std::getline(in, line);) {
    const auto at = line.find(key);
    if (at != std::string::npos) return std::atoi(line.c_str() + at + std::strlen(key) + 1);
  }
  return 0;
}

sar_status create(const char*, sar_event_sink, void*, void** instance, char*, size_t) {
  *instance = new Platform;
  return SAR_OK;
}
void destroy(void* instance) { delete static_cast<Platform*>(instance); }
sar_status add_vehicle(void* instance, const sar_platform_vehicle* v, int32_t* index, char* msg, size_t n) {
  Vehicle x;
  x.width = yaml_int(v->thermal_camera_yaml, "image_width");
  x.height = yaml_int(v->thermal_camera_yaml, "image_height");
  if (x.width <= 0 || x.height <= 0 || !v->route_size) {
    say(msg, n, "abi1_platform: no camera size or route");
    return SAR_BAD_INPUT;
  }
  x.north = v->route[v->route_size / 2].north_m;
  x.east = v->route[v->route_size / 2].east_m;
  x.down = v->route[v->route_size / 2].down_m;
  x.pixels.assign(static_cast<size_t>(x.width) * x.height, 100);
  auto* p = static_cast<Platform*>(instance);
  p->vehicles.push_back(x);
  *index = static_cast<int32_t>(p->vehicles.size() - 1);
  return SAR_OK;
}
sar_status next_frame(void* instance, int32_t vehicle, sar_frame* frame, char*, size_t) {
  Vehicle& v = static_cast<Platform*>(instance)->vehicles.at(static_cast<size_t>(vehicle));
  if (v.next >= kFrames) return SAR_END;
  *frame = sar_frame{};  // the ABI-1 size: what comes after in a newer host's frame is untouched
  frame->frame_index = v.next;
  frame->state.t_s = 0.04 * (v.next + 1);
  frame->state.north_m = v.north + 0.1 * v.next;  // the detector checks this
  frame->state.east_m = v.east;
  frame->state.down_m = v.down;
  frame->state.tilt_rad = -M_PI / 2;
  frame->state.route_index = 2;
  frame->state.airborne = 1;
  frame->thermal = {v.pixels.data(), v.width, v.height, v.width, SAR_PIXEL_GRAY8};
  frame->colour = {nullptr, 0, 0, 0, 0};
  ++v.next;
  return SAR_OK;
}
sar_status truth(void*, sar_truth_body*, size_t, size_t* count, char*, size_t) {
  *count = 0;
  return SAR_OK;
}
sar_status position(void*, int32_t, double* n, double* e, double* d, char*, size_t) {
  *n = *e = *d = NAN;
  return SAR_OK;
}
const sar_platform_api kApi = {sizeof(sar_platform_api), create, destroy, add_vehicle, next_frame, truth, position};
const sar_plugin_descriptor kDescriptor = {SAR_PLUGIN_ABI_VERSION, sizeof(sar_plugin_descriptor), "abi1_platform",
                                           SAR_PLUGIN_PLATFORM, nullptr, &kApi};
#else  // the detector
struct Detector {
  double first_north = NAN;
  long frames = 0;
};
sar_status create(const char*, sar_event_sink, void*, void** instance, char*, size_t) {
  *instance = new Detector;
  return SAR_OK;
}
void destroy(void* instance) { delete static_cast<Detector*>(instance); }
sar_status process(void* instance, const sar_frame* frame, sar_frame_result* result, char* msg, size_t n) {
  auto* d = static_cast<Detector*>(instance);
  if (!frame->thermal.data || frame->thermal.width_px <= 0) {
    say(msg, n, "abi1_detector: a frame without a thermal image");
    return SAR_ERROR;
  }
  if (std::isnan(d->first_north)) d->first_north = frame->state.north_m - 0.1 * static_cast<double>(frame->frame_index);
  // Fields at their ABI-1 places: the state the abi1 platform wrote (or a real one).
  if (!std::isfinite(frame->state.t_s) || !(frame->state.t_s > 0)) {
    say(msg, n, "abi1_detector: t_s not where ABI 1 has it");
    return SAR_ERROR;
  }
  *result = sar_frame_result{};
  ++d->frames;
  return SAR_OK;
}
sar_status finish(void*, char*, size_t) { return SAR_OK; }
const sar_detector_api kApi = {sizeof(sar_detector_api), create, destroy, process, finish};
const sar_plugin_descriptor kDescriptor = {SAR_PLUGIN_ABI_VERSION, sizeof(sar_plugin_descriptor), "abi1_detector",
                                           SAR_PLUGIN_DETECTOR, &kApi, nullptr};
#endif

}  // namespace

extern "C" __attribute__((visibility("default"))) const sar_plugin_descriptor* sar_plugin_entry(uint32_t) {
  return &kDescriptor;
}
