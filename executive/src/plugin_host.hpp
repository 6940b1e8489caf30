// The plugin host: loads plugins from configured directories only, checks the ABI (version, sizes,
// every function pointer) before calling anything, and keeps each library loaded while any
// instance made from it lives. Every failure is a sar::InputError naming the file.
#pragma once

#include <sar/plugin_api.h>

#include <filesystem>
#include <memory>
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

  /// dlopen(RTLD_NOW | RTLD_LOCAL) of an absolute path that is a regular file in a directory,
  /// neither world-writable; then sar_plugin_entry and the checks for `kind`.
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

class PlatformInstance {
 public:
  PlatformInstance(std::shared_ptr<PluginLibrary> library, const std::string& config_json, EventHandler* events);
  ~PlatformInstance();
  PlatformInstance(const PlatformInstance&) = delete;
  PlatformInstance& operator=(const PlatformInstance&) = delete;
  int add_vehicle(const sar_platform_vehicle& vehicle);  ///< sar::InputError naming the plugin on failure
  CallStatus next_frame(int vehicle, sar_frame& frame);
  struct TruthBody {
    std::string id;
    double north_m, east_m, lat_deg, lon_deg;
    bool dummy;
  };
  [[nodiscard]] std::vector<TruthBody> truth();

 private:
  std::shared_ptr<PluginLibrary> library_;
  const sar_platform_api* api_;
  void* instance_ = nullptr;
};

}  // namespace sar::executive
