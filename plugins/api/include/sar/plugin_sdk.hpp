// For plugin authors: wraps a C++ class into the C function tables of sar/plugin_api.h and
// catches every exception at the boundary, turning it into a status and a message. Plugins build
// with hidden visibility; SAR_PLUGIN_EXPORT marks the one exported entry.
#pragma once

#include <sar/plugin_api.h>

#include <algorithm>
#include <cstring>
#include <exception>
#include <memory>
#include <stdexcept>
#include <string>

#define SAR_PLUGIN_EXPORT extern "C" __attribute__((visibility("default")))

namespace sar::plugin {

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
          static_cast<T*>(instance)->process(*frame, *result);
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
/// sar_platform_vehicle&), sar_status next_frame(int, sar_frame&), std::size_t truth(sar_truth_body*,
/// std::size_t capacity), void true_position(int, double[3]).
template <typename T>
const sar_platform_api* platform_table() {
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
        return guarded(msg, n, [&] { return static_cast<T*>(instance)->next_frame(vehicle, *frame); });
      },
      [](void* instance, sar_truth_body* bodies, std::size_t capacity, std::size_t* count, char* msg, std::size_t n) {
        return guarded(msg, n, [&] {
          *count = static_cast<T*>(instance)->truth(bodies, capacity);
          return SAR_OK;
        });
      },
      [](void* instance, int32_t vehicle, double* north_m, double* east_m, double* down_m, char* msg, std::size_t n) {
        return guarded(msg, n, [&] {
          double p[3];
          static_cast<T*>(instance)->true_position(vehicle, p);
          *north_m = p[0];
          *east_m = p[1];
          *down_m = p[2];
          return SAR_OK;
        });
      },
  };
  return &table;
}

}  // namespace sar::plugin
