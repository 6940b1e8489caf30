# Tests mirror the layers; each suite carries its layer's ctest label (ctest -L geo).
include(GoogleTest)

add_library(sar_test_support INTERFACE)
target_include_directories(sar_test_support INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_compile_definitions(sar_test_support INTERFACE SAR_DEFAULT_DATA_DIR="${SAR_DEFAULT_DATA_DIR}"
  SAR_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
target_link_libraries(sar_test_support INTERFACE GTest::gtest GTest::gtest_main sar_build_flags)

# sar_add_test(<name> LABEL <layer> SOURCES <files...> LIBS <targets...>)
function(sar_add_test name)
  cmake_parse_arguments(T "" "LABEL" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE sar_test_support ${T_LIBS})
  gtest_discover_tests(${name} PROPERTIES LABELS ${T_LABEL} DISCOVERY_TIMEOUT 60)
endfunction()

add_subdirectory(geo)
add_subdirectory(detection)
add_subdirectory(db)
add_subdirectory(fleet)
add_subdirectory(executive)
add_subdirectory(planning)
add_subdirectory(sim)
add_subdirectory(flight)
add_subdirectory(report)
