// Loading and checking plugins (docs/plugins.md).
#include "plugin_host.hpp"

#include <sar/geo/error.hpp>

#include <dlfcn.h>
#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <cstring>

namespace sar::executive {
namespace {

namespace fs = std::filesystem;
constexpr std::size_t kMessageSize = 512;

void refuse_if_writable_by_all(const fs::path& p, const fs::path& file) {
  struct stat st {};
  if (::stat(p.c_str(), &st) != 0) throw InputError(file.string() + ": cannot stat " + p.string());
  if (st.st_mode & S_IWOTH)
    throw InputError(file.string() + ": refused: " + p.string() + " is writable by every user");
}

void sink(void* context, const sar_event* event) noexcept {
  if (!context || !event) return;
  try {
    static_cast<EventHandler*>(context)->on_event(*event);
  } catch (...) {
    // An event the host cannot record must not unwind through the plugin's C frames.
  }
}

std::string message_of(const std::array<char, kMessageSize>& buffer) {
  const std::string s(buffer.data());
  return s.empty() ? "(no message)" : s;
}

}  // namespace

PluginLibrary::~PluginLibrary() {
  if (handle_) ::dlclose(handle_);
}

std::shared_ptr<PluginLibrary> PluginLibrary::load(const fs::path& file, sar_plugin_kind kind) {
  if (file.is_relative()) throw InputError(file.string() + ": refused: plugins load from absolute paths only");
  if (!fs::is_regular_file(file)) throw InputError(file.string() + ": no such plugin file");
  refuse_if_writable_by_all(file, file);
  refuse_if_writable_by_all(file.parent_path(), file);
  ::dlerror();
  void* handle = ::dlopen(file.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (!handle) {
    const char* why = ::dlerror();
    throw InputError(file.string() + ": not a loadable plugin: " + (why ? why : "dlopen failed"));
  }
  std::shared_ptr<PluginLibrary> lib(new PluginLibrary(file, handle));
  const auto entry = reinterpret_cast<sar_plugin_entry_fn>(::dlsym(handle, SAR_PLUGIN_ENTRY_SYMBOL));
  if (!entry) throw InputError(file.string() + ": no " SAR_PLUGIN_ENTRY_SYMBOL " symbol: not a sar plugin");
  const sar_plugin_descriptor* d = entry(SAR_PLUGIN_ABI_VERSION);
  if (!d) throw InputError(file.string() + ": " SAR_PLUGIN_ENTRY_SYMBOL " returned no descriptor");
  if (d->abi_version != SAR_PLUGIN_ABI_VERSION)
    throw InputError(file.string() + ": plugin ABI version " + std::to_string(d->abi_version) + ", this host speaks " +
                     std::to_string(SAR_PLUGIN_ABI_VERSION));
  if (d->struct_size < sizeof(sar_plugin_descriptor))
    throw InputError(file.string() + ": descriptor is " + std::to_string(d->struct_size) + " bytes, expected at least " +
                     std::to_string(sizeof(sar_plugin_descriptor)));
  const std::string name = d->name ? d->name : "?";
  if (d->kind != kind)
    throw InputError(file.string() + ": plugin '" + name + "' is a " +
                     (d->kind == SAR_PLUGIN_DETECTOR ? "detector" : d->kind == SAR_PLUGIN_PLATFORM ? "platform" : "?") +
                     ", a " + (kind == SAR_PLUGIN_DETECTOR ? "detector" : "platform") + " is needed here");
  auto need = [&](const void* fn, const char* what) {
    if (!fn) throw InputError(file.string() + ": plugin '" + name + "': " + what + " is null");
  };
  if (kind == SAR_PLUGIN_DETECTOR) {
    need(d->detector, "detector table");
    if (d->detector->struct_size < sizeof(sar_detector_api))
      throw InputError(file.string() + ": detector table is " + std::to_string(d->detector->struct_size) +
                       " bytes, expected at least " + std::to_string(sizeof(sar_detector_api)));
    need(reinterpret_cast<const void*>(d->detector->create), "detector.create");
    need(reinterpret_cast<const void*>(d->detector->destroy), "detector.destroy");
    need(reinterpret_cast<const void*>(d->detector->process_frame), "detector.process_frame");
    need(reinterpret_cast<const void*>(d->detector->finish), "detector.finish");
  } else {
    need(d->platform, "platform table");
    if (d->platform->struct_size < sizeof(sar_platform_api))
      throw InputError(file.string() + ": platform table is " + std::to_string(d->platform->struct_size) +
                       " bytes, expected at least " + std::to_string(sizeof(sar_platform_api)));
    need(reinterpret_cast<const void*>(d->platform->create), "platform.create");
    need(reinterpret_cast<const void*>(d->platform->destroy), "platform.destroy");
    need(reinterpret_cast<const void*>(d->platform->add_vehicle), "platform.add_vehicle");
    need(reinterpret_cast<const void*>(d->platform->next_frame), "platform.next_frame");
    need(reinterpret_cast<const void*>(d->platform->truth_bodies), "platform.truth_bodies");
    need(reinterpret_cast<const void*>(d->platform->true_position), "platform.true_position");
  }
  lib->descriptor_ = d;
  return lib;
}

fs::path find_plugin(const std::string& name, const std::vector<fs::path>& dirs) {
  std::string tried;
  for (const auto& d : dirs) {
    if (d.is_relative()) throw InputError("plugin directory '" + d.string() + "' is relative: refused");
    const fs::path f = d / (name + ".so");
    if (fs::exists(f)) return f;
    tried += (tried.empty() ? "" : ", ") + d.string();
  }
  throw InputError("plugin '" + name + "' not found in " + (tried.empty() ? "(no directories)" : tried));
}

fs::path default_plugin_dir() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (ec) throw RuntimeFault("cannot find the running binary (/proc/self/exe)");
  return exe.parent_path().parent_path() / "lib" / "sar" / "plugins";
}

// ---------------------------------------------------------------------------------------------

DetectorInstance::DetectorInstance(std::shared_ptr<PluginLibrary> library, const std::string& config_json,
                                   EventHandler* events)
    : library_(std::move(library)), api_(library_->descriptor().detector) {
  std::array<char, kMessageSize> msg{};
  const sar_status s = api_->create(config_json.c_str(), &sink, events, &instance_, msg.data(), msg.size());
  if (s != SAR_OK || !instance_)
    throw InputError(library_->file().string() + ": create failed: " + message_of(msg));
}

DetectorInstance::~DetectorInstance() {
  if (instance_) api_->destroy(instance_);
}

CallStatus DetectorInstance::process(const sar_frame& frame, sar_frame_result& result) {
  std::array<char, kMessageSize> msg{};
  const sar_status s = api_->process_frame(instance_, &frame, &result, msg.data(), msg.size());
  return {s, s == SAR_OK ? std::string() : message_of(msg)};
}

CallStatus DetectorInstance::finish() {
  std::array<char, kMessageSize> msg{};
  const sar_status s = api_->finish(instance_, msg.data(), msg.size());
  return {s, s == SAR_OK ? std::string() : message_of(msg)};
}

PlatformInstance::PlatformInstance(std::shared_ptr<PluginLibrary> library, const std::string& config_json,
                                   EventHandler* events)
    : library_(std::move(library)), api_(library_->descriptor().platform) {
  std::array<char, kMessageSize> msg{};
  const sar_status s = api_->create(config_json.c_str(), &sink, events, &instance_, msg.data(), msg.size());
  if (s != SAR_OK || !instance_)
    throw InputError(library_->file().string() + ": create failed: " + message_of(msg));
}

PlatformInstance::~PlatformInstance() {
  if (instance_) api_->destroy(instance_);
}

int PlatformInstance::add_vehicle(const sar_platform_vehicle& vehicle) {
  std::array<char, kMessageSize> msg{};
  int32_t index = -1;
  if (api_->add_vehicle(instance_, &vehicle, &index, msg.data(), msg.size()) != SAR_OK)
    throw InputError(library_->file().string() + ": add_vehicle " + (vehicle.id ? vehicle.id : "?") + ": " +
                     message_of(msg));
  return index;
}

CallStatus PlatformInstance::next_frame(int vehicle, sar_frame& frame) {
  std::array<char, kMessageSize> msg{};
  const sar_status s = api_->next_frame(instance_, vehicle, &frame, msg.data(), msg.size());
  return {s, s == SAR_OK || s == SAR_END ? std::string() : message_of(msg)};
}

std::vector<PlatformInstance::TruthBody> PlatformInstance::truth() {
  std::array<char, kMessageSize> msg{};
  std::vector<sar_truth_body> buffer(256);
  std::size_t n = 0;
  if (api_->truth_bodies(instance_, buffer.data(), buffer.size(), &n, msg.data(), msg.size()) != SAR_OK)
    throw RuntimeFault(library_->file().string() + ": truth_bodies: " + message_of(msg));
  if (n > buffer.size()) {
    buffer.resize(n);
    if (api_->truth_bodies(instance_, buffer.data(), buffer.size(), &n, msg.data(), msg.size()) != SAR_OK)
      throw RuntimeFault(library_->file().string() + ": truth_bodies: " + message_of(msg));
  }
  std::vector<TruthBody> out;
  for (std::size_t i = 0; i < std::min(n, buffer.size()); ++i) {
    const auto& b = buffer[i];
    out.push_back({std::string(b.id, strnlen(b.id, sizeof b.id)), b.north_m, b.east_m, b.lat_deg, b.lon_deg,
                   b.dummy != 0});
  }
  return out;
}

}  // namespace sar::executive
