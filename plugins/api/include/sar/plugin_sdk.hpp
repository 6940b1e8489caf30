// For plugin authors: wraps a C++ class into the C function tables of sar/plugin_api.h and
// catches every exception at the boundary, turning it into a status and a message. Plugins build
// with hidden visibility; SAR_PLUGIN_EXPORT marks the one exported entry.
#pragma once

#include <sar/plugin_api.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <exception>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <type_traits>

#define SAR_PLUGIN_EXPORT extern "C" __attribute__((visibility("default")))

namespace sar::plugin {

/// The ABI of the host that loaded this plugin (what it passed to sar_plugin_entry).
inline std::uint32_t& host_abi() {
  static std::uint32_t version = 1;
  return version;
}

}  // namespace sar::plugin

/// Defines the plugin's one exported entry: remembers the host's ABI, returns the descriptor.
#define SAR_PLUGIN_DEFINE_ENTRY(descriptor)                                                   \
  SAR_PLUGIN_EXPORT const sar_plugin_descriptor* sar_plugin_entry(uint32_t host_abi_version) { \
    ::sar::plugin::host_abi() = host_abi_version;                                             \
    return &(descriptor);                                                                     \
  }

namespace sar::plugin {

/// The bytes of sar_frame an ABI-1 side knows.
inline constexpr std::size_t kFrameAbi1Size = offsetof(sar_frame, struct_size);

/// A frame from the host as this plugin's sar_frame: the host's own when it is as large, else its
/// ABI-1 part with the later fields at their defaults (an older host).
inline sar_frame frame_from_host(const sar_frame& in) {
  sar_frame out{};
  const std::size_t have = host_abi() >= 2 ? std::min<std::size_t>(in.struct_size, sizeof(sar_frame)) : kFrameAbi1Size;
  std::memcpy(&out, &in, std::max(have, kFrameAbi1Size));
  out.struct_size = sizeof(sar_frame);
  return out;
}

/// Hands a frame to the host: no more than its buffer holds, with struct_size set to what was
/// written (an ABI-1 host's buffer has no struct_size).
inline void frame_to_host(const sar_frame& frame, sar_frame& out) {
  if (host_abi() < 2) {
    std::memcpy(&out, &frame, kFrameAbi1Size);
    return;
  }
  const std::size_t n = std::max(kFrameAbi1Size, std::min<std::size_t>(out.struct_size, sizeof(sar_frame)));
  std::memcpy(&out, &frame, n);
  out.struct_size = static_cast<uint32_t>(n);
}

/// Thrown inside a plugin for bad configuration or bad data: becomes SAR_BAD_INPUT.
struct BadInput : std::runtime_error {
  using std::runtime_error::runtime_error;
};

inline void write_message(char* message, std::size_t size, const std::string& text) {
  if (!message || size == 0) return;
  const std::size_t n = std::min(size - 1, text.size());
  std::memcpy(message, text.data(), n);
  message[n] = '\0';
}

/// Thrown by a platform's next_frame for a tick without a usable frame: becomes SAR_NO_FRAME with
/// the reason (the frame's time, as set before the throw, still reaches the host).
struct NoFrame : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Runs f, mapping exceptions to statuses. f returns a sar_status.
template <typename F>
sar_status guarded(char* message, std::size_t size, F&& f) noexcept {
  try {
    return f();
  } catch (const BadInput& e) {
    write_message(message, size, e.what());
    return SAR_BAD_INPUT;
  } catch (const std::exception& e) {
    write_message(message, size, e.what());
    return SAR_ERROR;
  } catch (...) {
    write_message(message, size, "unknown exception");
    return SAR_ERROR;
  }
}

/// The host's event sink, bound to its context.
class EventSink {
 public:
  EventSink(sar_event_sink sink, void* context) : sink_(sink), context_(context) {}
  void emit(const sar_event& e) const {
    if (sink_) sink_(context_, &e);
  }
  void fault(double t_s, const std::string& text) const {
    sar_event e{};
    e.kind = SAR_EVENT_FAULT;
    e.t_s = t_s;
    write_message(e.text, sizeof e.text, text);
    emit(e);
  }

 private:
  sar_event_sink sink_;
  void* context_;
};

/// A detector class T: T(const std::string& config_json, EventSink), void process(const sar_frame&,
/// sar_frame_result&), void finish().
template <typename T>
const sar_detector_api* detector_table() {
  static const sar_detector_api table = {
      sizeof(sar_detector_api),
      [](const char* config, sar_event_sink sink, void* ctx, void** instance, char* msg, std::size_t n) {
        return guarded(msg, n, [&] {
          *instance = new T(config ? config : "{}", EventSink(sink, ctx));
          return SAR_OK;
        });
      },
      [](void* instance) { delete static_cast<T*>(instance); },
      [](void* instance, const sar_frame* frame, sar_frame_result* result, char* msg, std::size_t n) {
        return guarded(msg, n, [&] {
          *result = sar_frame_result{};
          static_cast<T*>(instance)->process(frame_from_host(*frame), *result);
          return SAR_OK;
        });
      },
      [](void* instance, char* msg, std::size_t n) {
        return guarded(msg, n, [&] {
          static_cast<T*>(instance)->finish();
          return SAR_OK;
        });
      },
  };
  return &table;
}

/// A platform class T: T(const std::string& config_json, EventSink), int add_vehicle(const
/// sar_platform_vehicle&), sar_status next_frame(int, sar_frame&); and where it has them (else the
/// table's entry is NULL): std::optional<std::size_t> truth(sar_truth_body*, std::size_t capacity)
/// (nullopt: no truth for this run), void
/// true_position(int, double[3]), bool flies_routes(), long frames_expected(int).
template <typename T>
const sar_platform_api* platform_table() {
  using TruthFn = decltype(sar_platform_api::truth_bodies);
  using PositionFn = decltype(sar_platform_api::true_position);
  using InfoFn = decltype(sar_platform_api::info);
  using VehicleInfoFn = decltype(sar_platform_api::vehicle_info);
  TruthFn truth = nullptr;
  if constexpr (requires(T& t, sar_truth_body* b) { t.truth(b, std::size_t{}); })
    truth = [](void* instance, sar_truth_body* bodies, std::size_t capacity, std::size_t* count, char* msg,
               std::size_t n) {
      return guarded(msg, n, [&] {
        static_assert(std::is_same_v<decltype(static_cast<T*>(instance)->truth(bodies, capacity)),
                                     std::optional<std::size_t>>,
                      "truth() returns std::optional<std::size_t>: nullopt for no truth, 0 for no body");
        const std::optional<std::size_t> held = static_cast<T*>(instance)->truth(bodies, capacity);
        if (!held) return SAR_END;
        *count = *held;
        return SAR_OK;
      });
    };
  PositionFn position = nullptr;
  if constexpr (requires(T& t, double* p) { t.true_position(0, p); })
    position = [](void* instance, int32_t vehicle, double* north_m, double* east_m, double* down_m, char* msg,
                  std::size_t n) {
      return guarded(msg, n, [&] {
        double p[3];
        static_cast<T*>(instance)->true_position(vehicle, p);
        *north_m = p[0];
        *east_m = p[1];
        *down_m = p[2];
        return SAR_OK;
      });
    };
  InfoFn info = nullptr;
  if constexpr (requires(T& t) { t.flies_routes(); })
    info = [](void* instance, sar_platform_info* out, char* msg, std::size_t n) {
      return guarded(msg, n, [&] {
        sar_platform_info i{};
        i.struct_size = sizeof i;
        i.flies_routes = static_cast<T*>(instance)->flies_routes() ? 1 : 0;
        std::memcpy(out, &i, std::min<std::size_t>(out->struct_size, sizeof i));
        return SAR_OK;
      });
    };
  VehicleInfoFn vehicle_info = nullptr;
  if constexpr (requires(T& t) { t.frames_expected(0); })
    vehicle_info = [](void* instance, int32_t vehicle, sar_vehicle_info* out, char* msg, std::size_t n) {
      return guarded(msg, n, [&] {
        sar_vehicle_info i{};
        i.struct_size = sizeof i;
        i.frames_expected = static_cast<T*>(instance)->frames_expected(vehicle);
        std::memcpy(out, &i, std::min<std::size_t>(out->struct_size, sizeof i));
        return SAR_OK;
      });
    };
  static const sar_platform_api table = {
      sizeof(sar_platform_api),
      [](const char* config, sar_event_sink sink, void* ctx, void** instance, char* msg, std::size_t n) {
        return guarded(msg, n, [&] {
          *instance = new T(config ? config : "{}", EventSink(sink, ctx));
          return SAR_OK;
        });
      },
      [](void* instance) { delete static_cast<T*>(instance); },
      [](void* instance, const sar_platform_vehicle* v, int32_t* index, char* msg, std::size_t n) {
        return guarded(msg, n, [&] {
          *index = static_cast<T*>(instance)->add_vehicle(*v);
          return SAR_OK;
        });
      },
      [](void* instance, int32_t vehicle, sar_frame* frame, char* msg, std::size_t n) {
        return guarded(msg, n, [&] {
          sar_frame mine{};
          mine.struct_size = sizeof mine;
          sar_status s = SAR_OK;
          try {
            s = static_cast<T*>(instance)->next_frame(vehicle, mine);
          } catch (const NoFrame& e) {
            write_message(msg, n, e.what());
            s = SAR_NO_FRAME;
          }
          frame_to_host(mine, *frame);
          return s;
        });
      },
      truth,
      position,
      info,
      vehicle_info,
  };
  return &table;
}

}  // namespace sar::plugin
