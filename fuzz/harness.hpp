// What every harness shares: the input as text, a scratch file for readers that take a path, and
// the rule that only sar::InputError (a clear refusal) may come out of a parser.
#pragma once

#include <sar/geo/error.hpp>

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

namespace sar::fuzz {

inline std::string text(const uint8_t* data, size_t size) { return std::string(reinterpret_cast<const char*>(data), size); }

/// A file of this process in /dev/shm (or /tmp) holding the input, for readers that open paths.
inline std::filesystem::path scratch(const std::string& name, const uint8_t* data, size_t size) {
  static const std::filesystem::path dir = [] {
    const std::filesystem::path shm = "/dev/shm";
    const auto base = std::filesystem::exists(shm) ? shm : std::filesystem::temp_directory_path();
    auto d = base / ("sar-fuzz-" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    return d;
  }();
  const auto file = dir / name;
  std::ofstream(file, std::ios::binary).write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  return file;
}

}  // namespace sar::fuzz

/// The body of a harness: any exception but sar::InputError is a finding (abort, so libFuzzer
/// keeps the input).
#define SAR_FUZZ_ONLY_INPUT_ERRORS(...) \
  try {                                 \
    __VA_ARGS__;                        \
  } catch (const sar::InputError&) {    \
  }
