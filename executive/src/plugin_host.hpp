// The plugin host: loads plugins from configured directories only, checks the ABI (version, sizes,
// every function pointer) before calling anything, and keeps each library loaded while any
// instance made from it lives. Every failure is a sar::InputError naming the file.
#pragma once

#include <sar/plugin_api.h>

#include <atomic>
#include <filesystem>
#include <memory>
#include <optional>
#include <shared_mutex>
#include <string>
#include <vector>

namespace sar::executive {

/// One loaded shared object and its checked descriptor.
class PluginLibrary {
 public:
  ~PluginLibrary();
  PluginLibrary(const PluginLibrary&) = delete;
  PluginLibrary& operator=(const PluginLibrary&) = delete;
  [[nodiscard]] const std::filesystem::path& file() const { return file_; }
  [[nodiscard]] const sar_plugin_descriptor& descriptor() const { return *descriptor_; }

  /// dlopen(RTLD_NOW | RTLD_LOCAL) of an absolute path that is a regular file whose resolved path
  /// (links followed) and every folder on it are owned by root or this user and writable by no
  /// one else (a sticky folder excepted); then sar_plugin_entry and the checks for `kind`.
  [[nodiscard]] static std::shared_ptr<PluginLibrary> load(const std::filesystem::path& file, sar_plugin_kind kind);

 private:
  PluginLibrary(std::filesystem::path file, void* handle) : file_(std::move(file)), handle_(handle) {}
  std::filesystem::path file_;
  void* handle_ = nullptr;
  const sar_plugin_descriptor* descriptor_ = nullptr;
};

/// `<name>.so` in the first directory holding it; the directories must be absolute.
[[nodiscard]] std::filesystem::path find_plugin(const std::string& name, const std::vector<std::filesystem::path>& dirs);
/// lib/sar/plugins beside the running binary's bin/ directory.
[[nodiscard]] std::filesystem::path default_plugin_dir();

/// Receives the events a plugin emits (from the thread that called it).
class EventHandler {
 public:
  virtual ~EventHandler() = default;
  virtual void on_event(const sar_event& event) = 0;
};

/// Result of one call across the boundary.
struct CallStatus {
  sar_status status = SAR_OK;
  std::string message;
  [[nodiscard]] bool ok() const { return status == SAR_OK; }
};

class DetectorInstance {
 public:
  DetectorInstance(std::shared_ptr<PluginLibrary> library, const std::string& config_json, EventHandler* events);
  ~DetectorInstance();
  DetectorInstance(const DetectorInstance&) = delete;
  DetectorInstance& operator=(const DetectorInstance&) = delete;
  CallStatus process(const sar_frame& frame, sar_frame_result& result);
  CallStatus finish();

 private:
  std::shared_ptr<PluginLibrary> library_;  // outlives instance_
  const sar_detector_api* api_;
  void* instance_ = nullptr;
};

/// The platform contract of plugin_api.h, kept by the host: next_frame runs concurrently for
/// different vehicles (a shared lock), never twice at once for one vehicle (a RuntimeFault names
/// the vehicle), and every other call holds the lock alone, so none overlaps a next_frame.
class PlatformInstance {
 public:
  PlatformInstance(std::shared_ptr<PluginLibrary> library, const std::string& config_json, EventHandler* events);
  ~PlatformInstance();
  PlatformInstance(const PlatformInstance&) = delete;
  PlatformInstance& operator=(const PlatformInstance&) = delete;
  int add_vehicle(const sar_platform_vehicle& vehicle);  ///< sar::InputError naming the plugin on failure
  /// The next frame; `frame` is reset to the defaults first (an older plugin writes less).
  CallStatus next_frame(int vehicle, sar_frame& frame);
  /// Whether the vehicles fly the routes handed in (false: recorded tracks are replayed).
  [[nodiscard]] bool flies_routes();
  /// Frame pairs the platform will deliver for a vehicle; -1 when it does not say.
  [[nodiscard]] long frames_expected(int vehicle);
  struct TruthBody {
    std::string id;
    double north_m, east_m, lat_deg, lon_deg;
    bool dummy;
  };
  /// The platform's truth (perhaps of no body); nullopt when it has none (its truth_bodies is NULL
  /// or says SAR_END).
  [[nodiscard]] std::optional<std::vector<TruthBody>> truth();

 private:
  std::shared_ptr<PluginLibrary> library_;
  const sar_platform_api* api_;
  void* instance_ = nullptr;
  std::shared_mutex calls_;
  // One flag per vehicle index, set while its next_frame runs; grown under the exclusive lock.
  std::vector<std::unique_ptr<std::atomic<bool>>> in_next_frame_;
};

}  // namespace sar::executive
