// A platform that checks the host keeps plugin_api.h's threading contract: next_frame may run
// concurrently for different vehicles, never twice at once for one vehicle, and no other call
// overlaps a next_frame. Each next_frame waits a little so that overlaps, if the host allowed
// them, would be seen. On destroy it writes what it saw to config "report" as JSON.
// Config "mode": "contract" (default) serves kFrames flat grey frames per vehicle;
// "stuck" answers SAR_ERROR for ever, without its clock moving (the host must give the vehicle up).
#include <sar/plugin_api.h>

#include <nlohmann/json.hpp>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace {

constexpr int kFrames = 60;
constexpr int kWidth = 768, kHeight = 576;  // data/cameras/pal-50deg.yaml

void say(char* message, size_t size, const std::string& text) {
  if (message && size) std::snprintf(message, size, "%s", text.c_str());
}

struct Vehicle {
  double north = 0, east = 0, down = 0;
  int next = 0;
  std::atomic<int> in_call{0};
  std::vector<uint8_t> pixels = std::vector<uint8_t>(static_cast<size_t>(kWidth) * kHeight, 100);
};

struct Platform {
  std::string report, mode = "contract";
  std::vector<std::unique_ptr<Vehicle>> vehicles;
  std::atomic<int> next_frames_running{0}, others_running{0};
  std::atomic<int> max_next_frames_running{0};
  std::atomic<long> next_frame_calls{0}, other_calls{0};
  std::mutex violations_mutex;
  std::vector<std::string> violations;

  void violation(const std::string& what) {
    const std::lock_guard lock(violations_mutex);
    if (violations.size() < 20) violations.push_back(what);
  }
  // Brackets a call that is not next_frame: none may overlap it.
  struct Other {
    Platform& p;
    explicit Other(Platform& platform, const char* name) : p(platform) {
      ++p.other_calls;
      if (p.others_running.fetch_add(1) != 0) p.violation(std::string(name) + " overlapped another call");
      if (p.next_frames_running.load() != 0) p.violation(std::string(name) + " overlapped a next_frame");
    }
    ~Other() { p.others_running.fetch_sub(1); }
  };
};

sar_status create(const char* config, sar_event_sink, void*, void** instance, char* msg, size_t n) {
  auto p = std::make_unique<Platform>();
  const auto j = nlohmann::json::parse(config ? config : "{}", nullptr, false);
  if (!j.is_object() || !j.contains("report") || !j["report"].is_string()) {
    say(msg, n, "contract_platform: config needs \"report\": a file");
    return SAR_BAD_INPUT;
  }
  p->report = j["report"].get<std::string>();
  if (j.contains("mode") && j["mode"].is_string()) p->mode = j["mode"].get<std::string>();
  *instance = p.release();
  return SAR_OK;
}

void destroy(void* instance) {
  auto* p = static_cast<Platform*>(instance);
  const nlohmann::json out = {{"violations", p->violations},
                              {"max_next_frames_running", p->max_next_frames_running.load()},
                              {"next_frame_calls", p->next_frame_calls.load()},
                              {"other_calls", p->other_calls.load()}};
  std::ofstream(p->report) << out.dump(1);
  delete p;
}

sar_status add_vehicle(void* instance, const sar_platform_vehicle* v, int32_t* index, char* msg, size_t n) {
  auto* p = static_cast<Platform*>(instance);
  const Platform::Other bracket(*p, "add_vehicle");
  if (!v->route_size) {
    say(msg, n, "contract_platform: no route");
    return SAR_BAD_INPUT;
  }
  auto x = std::make_unique<Vehicle>();
  x->north = v->route[v->route_size / 2].north_m;
  x->east = v->route[v->route_size / 2].east_m;
  x->down = v->route[v->route_size / 2].down_m;
  p->vehicles.push_back(std::move(x));
  *index = static_cast<int32_t>(p->vehicles.size() - 1);
  return SAR_OK;
}

sar_status next_frame(void* instance, int32_t vehicle, sar_frame* frame, char* msg, size_t n) {
  auto* p = static_cast<Platform*>(instance);
  ++p->next_frame_calls;
  if (vehicle < 0 || static_cast<size_t>(vehicle) >= p->vehicles.size()) {
    say(msg, n, "contract_platform: no vehicle " + std::to_string(vehicle));
    return SAR_BAD_INPUT;
  }
  Vehicle& v = *p->vehicles[static_cast<size_t>(vehicle)];
  if (p->mode == "stuck") {
    frame->state.t_s = 1.0;
    say(msg, n, "contract_platform: stuck");
    return SAR_ERROR;
  }
  const int running = p->next_frames_running.fetch_add(1) + 1;
  for (int seen = p->max_next_frames_running.load(); running > seen;)
    if (p->max_next_frames_running.compare_exchange_weak(seen, running)) break;
  if (v.in_call.fetch_add(1) != 0) p->violation("next_frame twice at once for vehicle " + std::to_string(vehicle));
  if (p->others_running.load() != 0) p->violation("next_frame overlapped another call");
  std::this_thread::sleep_for(std::chrono::milliseconds(2));
  sar_status status = SAR_END;
  if (v.next < kFrames) {
    frame->frame_index = v.next;
    frame->state.t_s = 0.04 * (v.next + 1);
    frame->state.north_m = v.north;
    frame->state.east_m = v.east;
    frame->state.down_m = v.down;
    frame->state.tilt_rad = -M_PI / 2;
    frame->state.route_index = 2;
    frame->state.airborne = 1;
    frame->thermal = {v.pixels.data(), kWidth, kHeight, kWidth, SAR_PIXEL_GRAY8};
    ++v.next;
    status = SAR_OK;
  }
  v.in_call.fetch_sub(1);
  p->next_frames_running.fetch_sub(1);
  return status;
}

sar_status truth(void* instance, sar_truth_body*, size_t, size_t* count, char*, size_t) {
  const Platform::Other bracket(*static_cast<Platform*>(instance), "truth_bodies");
  *count = 0;
  return SAR_END;  // it knows no truth
}
sar_status position(void* instance, int32_t, double* north, double* east, double* down, char*, size_t) {
  const Platform::Other bracket(*static_cast<Platform*>(instance), "true_position");
  *north = *east = *down = NAN;
  return SAR_OK;
}
sar_status info(void* instance, sar_platform_info* out, char*, size_t) {
  const Platform::Other bracket(*static_cast<Platform*>(instance), "info");
  out->flies_routes = 1;
  return SAR_OK;
}
sar_status vehicle_info(void* instance, int32_t, sar_vehicle_info* out, char*, size_t) {
  auto* p = static_cast<Platform*>(instance);
  const Platform::Other bracket(*p, "vehicle_info");
  out->frames_expected = p->mode == "stuck" ? -1 : kFrames;
  return SAR_OK;
}

const sar_platform_api kApi = {sizeof(sar_platform_api), create, destroy, add_vehicle, next_frame, truth,
                               position, info, vehicle_info};
const sar_plugin_descriptor kDescriptor = {SAR_PLUGIN_ABI_VERSION, sizeof(sar_plugin_descriptor), "contract_platform",
                                           SAR_PLUGIN_PLATFORM, nullptr, &kApi};

}  // namespace

extern "C" __attribute__((visibility("default"))) const sar_plugin_descriptor* sar_plugin_entry(uint32_t) {
  return &kDescriptor;
}
