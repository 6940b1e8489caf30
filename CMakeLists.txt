# sar: onboard search and rescue for unmanned helicopters.
# One library target per layer (sar::<folder>); arrows only point down (docs/architecture.md).
cmake_minimum_required(VERSION 3.25)
project(sar VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(SAR_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(SAR_BUILD_TESTS "Build the GoogleTest suites" ON)
option(SAR_WERROR "Treat warnings in the project's own code as errors (scripts/test turns it on)" OFF)
option(SAR_FUZZ "Build the libFuzzer harnesses (clang only; scripts/fuzz)" OFF)

# Warnings and sanitizers apply to the project's own targets only, through this interface target.
add_library(sar_build_flags INTERFACE)
target_compile_options(sar_build_flags INTERFACE -Wall -Wextra -Wpedantic $<$<BOOL:${SAR_WERROR}>:-Werror>)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  # GCC 12's maybe-uninitialized is a middle-end warning: after inlining it reports false positives
  # inside Boost.Geometry (buffer, envelope of multi-geometries) and libstdc++'s <regex> at -O2/-O3
  # and under the sanitizers, which the system-header rule does not silence. clang keeps the check.
  target_compile_options(sar_build_flags INTERFACE -Wno-maybe-uninitialized)
endif()
if(SAR_SANITIZE OR SAR_FUZZ)
  target_compile_options(sar_build_flags INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer
                                                   -fno-sanitize-recover=undefined)
  target_link_options(sar_build_flags INTERFACE -fsanitize=address,undefined)
endif()
if(SAR_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "SAR_FUZZ needs clang (libFuzzer): configure with CXX=clang++ CC=clang")
  endif()
  target_compile_options(sar_build_flags INTERFACE -fsanitize=fuzzer-no-link)
  # libFuzzer's convention: checks no mutation could pass (a file's checksum) are skipped, so
  # the fuzzer reaches what lies behind them.
  target_compile_definitions(sar_build_flags INTERFACE FUZZING_BUILD_MODE_UNSAFE_FOR_PRODUCTION)
endif()

# Third-party libraries, all from Debian 12 packages (scripts/setup).
# GeographicLib ships only a find module, outside CMake's default search path.
list(APPEND CMAKE_MODULE_PATH /usr/share/cmake/geographiclib)
find_package(GeographicLib REQUIRED)
add_library(GeographicLib::GeographicLib INTERFACE IMPORTED)
target_include_directories(GeographicLib::GeographicLib INTERFACE ${GeographicLib_INCLUDE_DIRS})
target_link_libraries(GeographicLib::GeographicLib INTERFACE ${GeographicLib_LIBRARIES})

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc calib3d imgcodecs objdetect videoio)
find_package(Boost 1.74 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(benchmark REQUIRED)
find_package(GDAL CONFIG REQUIRED)          # elevation models (GeoTIFF)
find_package(exiv2 CONFIG REQUIRED)         # DJI XMP in recorded stills
find_package(CycloneDDS CONFIG REQUIRED)    # the fleet's DDS (and idlc_generate)
find_package(xgboost CONFIG REQUIRED)       # the thermal region model (gradient-boosted trees)

# Where tests and benchmarks find the shared real data; SAR_DATA_DIR in the environment wins.
set(SAR_DEFAULT_DATA_DIR "${CMAKE_SOURCE_DIR}/../shared/data")

# Everything may end up inside a plugin (a shared object).
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
add_subdirectory(geo)
add_subdirectory(db)
add_subdirectory(flight)
add_subdirectory(detection)
add_subdirectory(planning)
add_subdirectory(report)
add_subdirectory(fleet)
add_subdirectory(sim)
add_subdirectory(plugins)
add_subdirectory(tools)
add_subdirectory(executive)

if(SAR_FUZZ)
  add_subdirectory(fuzz)
endif()

if(SAR_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
  add_subdirectory(tests)
endif()
