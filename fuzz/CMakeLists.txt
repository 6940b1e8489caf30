# libFuzzer harnesses for every parser of outside input (scripts/fuzz runs them). Built only with
# clang and SAR_FUZZ=ON: the project's libraries then carry -fsanitize=fuzzer-no-link plus ASan
# and UBSan (the top CMakeLists.txt), each harness links -fsanitize=fuzzer.
function(sar_fuzz name)
  add_executable(fuzz_${name} ${name}.cpp)
  target_link_libraries(fuzz_${name} PRIVATE sar_build_flags ${ARGN})
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  set_target_properties(fuzz_${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
  target_compile_definitions(fuzz_${name} PRIVATE SAR_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
endfunction()

sar_fuzz(mission sar::executive)
sar_fuzz(world sar::sim)
sar_fuzz(geojson sar::geo)
sar_fuzz(camera_yaml sar::geo)
sar_fuzz(vehicles sar::planning)
sar_fuzz(map_db sar::db)
sar_fuzz(flight_folder sar::flight)
sar_fuzz(telemetry sar::flight)
sar_fuzz(dji_still sar::flight)
sar_fuzz(region_model sar::detection)
