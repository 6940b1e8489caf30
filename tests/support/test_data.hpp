// Where tests find the shared real data (../shared/data from the project root, or $SAR_DATA_DIR),
// and the skip that a test reports when it is not there: skipped with the reason, never passed.
#pragma once

#include <gtest/gtest.h>

#include <cstdlib>
#include <unistd.h>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace sar::test {

inline std::filesystem::path shared_data_dir() {
  if (const char* env = std::getenv("SAR_DATA_DIR"); env && *env) return env;
  return SAR_DEFAULT_DATA_DIR;
}

inline std::string read_text(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

/// A fresh, empty folder for one test's files. The process id keeps tests that ctest runs in
/// parallel (each in its own process, with the same unseeded std::rand()) out of each other's way.
inline std::filesystem::path scratch_dir(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("sar-test-" + name + "-" + std::to_string(::getpid()) + "-" + std::to_string(std::rand()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

}  // namespace sar::test

/// Skips the current test, with the reason, when the shared data set `subdir` is missing.
#define SAR_REQUIRE_SHARED_DATA(subdir)                                                             \
  do {                                                                                              \
    const auto sar_data_path_ = ::sar::test::shared_data_dir() / (subdir);                          \
    if (!std::filesystem::exists(sar_data_path_))                                                   \
      GTEST_SKIP() << "shared data not found at " << sar_data_path_.string()                        \
                   << " (set SAR_DATA_DIR to the folder holding " << (subdir) << ")";               \
  } while (0)
