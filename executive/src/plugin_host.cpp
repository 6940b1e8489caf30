// Loading and checking plugins (docs/plugins.md).
#include "plugin_host.hpp"

#include <sar/geo/error.hpp>

#include <dlfcn.h>
#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <cstddef>
#include <cstring>
#include <mutex>

namespace sar::executive {
namespace {

namespace fs = std::filesystem;
constexpr std::size_t kMessageSize = 512;
constexpr std::size_t kPlatformAbi1Size = offsetof(sar_platform_api, info);

// A function of a table, or NULL when an older plugin's shorter table has no such entry.
template <typename Table, typename Fn>
Fn optional_entry(const Table* table, Fn Table::*member) {
  const std::size_t end = reinterpret_cast<const char*>(&(table->*member)) - reinterpret_cast<const char*>(table) + sizeof(Fn);
  return table->struct_size >= end ? table->*member : nullptr;
}

// Whoever can change the file or any folder on its resolved path can change the code we run:
// each must be owned by root or by us and not writable by others (a folder with the sticky bit,
// like /tmp, keeps others from replacing what they do not own).
void refuse_unless_trusted(const fs::path& file) {
  std::error_code ec;
  const fs::path real = fs::canonical(file, ec);
  if (ec) throw InputError(file.string() + ": cannot resolve (" + ec.message() + ")");
  const uid_t me = ::geteuid();
  for (fs::path p = real;; p = p.parent_path()) {
    struct stat st {};
    if (::lstat(p.c_str(), &st) != 0) throw InputError(file.string() + ": cannot stat " + p.string());
    const bool folder = S_ISDIR(st.st_mode);
    const std::string what = p == real ? "the plugin file" : "the folder " + p.string();
    if ((st.st_mode & S_IWOTH) && !(folder && (st.st_mode & S_ISVTX)))
      throw InputError(file.string() + ": refused: " + (p == real ? real.string() : p.string()) +
                       " is writable by every user" + (real != fs::absolute(file) ? " (the link resolves to " + real.string() + ")" : ""));
    if (st.st_uid != 0 && st.st_uid != me && !(folder && (st.st_mode & S_ISVTX)))
      throw InputError(file.string() + ": refused: " + what + " belongs to another user (uid " +
                       std::to_string(st.st_uid) + ")");
    if (p == p.parent_path()) break;
  }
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
  refuse_unless_trusted(file);
  ::dlerror();
  // The resolved path: what was checked is what is loaded.
  const fs::path real = fs::canonical(file);
  void* handle = ::dlopen(real.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (!handle) {
    const char* why = ::dlerror();
    throw InputError(file.string() + ": not a loadable plugin: " + (why ? why : "dlopen failed"));
  }
  std::shared_ptr<PluginLibrary> lib(new PluginLibrary(file, handle));
  const auto entry = reinterpret_cast<sar_plugin_entry_fn>(::dlsym(handle, SAR_PLUGIN_ENTRY_SYMBOL));
  if (!entry) throw InputError(file.string() + ": no " SAR_PLUGIN_ENTRY_SYMBOL " symbol: not a sar plugin");
  const sar_plugin_descriptor* d = entry(SAR_PLUGIN_ABI_VERSION);
  if (!d) throw InputError(file.string() + ": " SAR_PLUGIN_ENTRY_SYMBOL " returned no descriptor");
  if (d->abi_version < SAR_PLUGIN_ABI_OLDEST || d->abi_version > SAR_PLUGIN_ABI_VERSION)
    throw InputError(file.string() + ": plugin ABI version " + std::to_string(d->abi_version) + ", this host speaks " +
                     std::to_string(SAR_PLUGIN_ABI_OLDEST) + " to " + std::to_string(SAR_PLUGIN_ABI_VERSION));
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
    // ABI 1's table ends with true_position; what came later is optional.
    if (d->platform->struct_size < kPlatformAbi1Size)
      throw InputError(file.string() + ": platform table is " + std::to_string(d->platform->struct_size) +
                       " bytes, expected at least " + std::to_string(kPlatformAbi1Size));
    need(reinterpret_cast<const void*>(d->platform->create), "platform.create");
    need(reinterpret_cast<const void*>(d->platform->destroy), "platform.destroy");
    need(reinterpret_cast<const void*>(d->platform->add_vehicle), "platform.add_vehicle");
    need(reinterpret_cast<const void*>(d->platform->next_frame), "platform.next_frame");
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
  const std::unique_lock alone(calls_);
  std::array<char, kMessageSize> msg{};
  int32_t index = -1;
  if (api_->add_vehicle(instance_, &vehicle, &index, msg.data(), msg.size()) != SAR_OK)
    throw InputError(library_->file().string() + ": add_vehicle " + (vehicle.id ? vehicle.id : "?") + ": " +
                     message_of(msg));
  if (index < 0 || index > 1'000'000)
    throw InputError(library_->file().string() + ": add_vehicle " + (vehicle.id ? vehicle.id : "?") +
                     ": returned vehicle index " + std::to_string(index));
  while (in_next_frame_.size() <= static_cast<std::size_t>(index))
    in_next_frame_.push_back(std::make_unique<std::atomic<bool>>(false));
  return index;
}

CallStatus PlatformInstance::next_frame(int vehicle, sar_frame& frame) {
  const std::shared_lock beside_other_vehicles(calls_);
  if (vehicle < 0 || static_cast<std::size_t>(vehicle) >= in_next_frame_.size())
    throw RuntimeFault(library_->file().string() + ": next_frame for vehicle index " + std::to_string(vehicle) +
                       ", which add_vehicle never returned");
  std::atomic<bool>& busy = *in_next_frame_[static_cast<std::size_t>(vehicle)];
  if (busy.exchange(true))
    throw RuntimeFault(library_->file().string() + ": next_frame for vehicle index " + std::to_string(vehicle) +
                       " while one for it runs (the host broke the platform contract)");
  struct Release {
    std::atomic<bool>& flag;
    ~Release() { flag.store(false); }
  } release{busy};
  std::array<char, kMessageSize> msg{};
  // Defaults for what an older platform does not write (plugin_api.h).
  frame = sar_frame{};
  frame.struct_size = sizeof(sar_frame);
  const sar_status s = api_->next_frame(instance_, vehicle, &frame, msg.data(), msg.size());
  return {s, s == SAR_OK || s == SAR_END ? std::string() : message_of(msg)};
}

bool PlatformInstance::flies_routes() {
  const std::unique_lock alone(calls_);
  const auto fn = optional_entry(api_, &sar_platform_api::info);
  if (!fn) return true;
  std::array<char, kMessageSize> msg{};
  sar_platform_info info{};
  info.struct_size = sizeof info;
  info.flies_routes = 1;
  if (fn(instance_, &info, msg.data(), msg.size()) != SAR_OK)
    throw InputError(library_->file().string() + ": info: " + message_of(msg));
  return info.flies_routes != 0;
}

long PlatformInstance::frames_expected(int vehicle) {
  const std::unique_lock alone(calls_);
  const auto fn = optional_entry(api_, &sar_platform_api::vehicle_info);
  if (!fn) return -1;
  std::array<char, kMessageSize> msg{};
  sar_vehicle_info info{};
  info.struct_size = sizeof info;
  info.frames_expected = -1;
  if (fn(instance_, vehicle, &info, msg.data(), msg.size()) != SAR_OK) return -1;
  return static_cast<long>(info.frames_expected);
}

std::optional<std::vector<PlatformInstance::TruthBody>> PlatformInstance::truth() {
  const std::unique_lock alone(calls_);
  if (!api_->truth_bodies) return std::nullopt;  // a platform without truth: nothing to evaluate against
  std::array<char, kMessageSize> msg{};
  std::vector<sar_truth_body> buffer(256);
  std::size_t n = 0;
  const sar_status status =
      api_->truth_bodies(instance_, buffer.data(), buffer.size(), &n, msg.data(), msg.size());
  if (status == SAR_END) return std::nullopt;
  if (status != SAR_OK) throw RuntimeFault(library_->file().string() + ": truth_bodies: " + message_of(msg));
  if (n == 0 && library_->descriptor().abi_version < 3)
    return std::nullopt;  // before ABI 3 none meant no truth
  if (n > 1'000'000) throw RuntimeFault(library_->file().string() + ": truth_bodies: " + std::to_string(n) + " bodies");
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
