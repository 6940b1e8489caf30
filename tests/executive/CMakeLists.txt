# Plugins made for the host's fault tests, in their own directory (the host loads only from
# configured directories).
set(SAR_TEST_PLUGIN_DIR ${CMAKE_CURRENT_BINARY_DIR}/test-plugins)
function(sar_test_plugin name)
  add_library(${name} MODULE ${ARGN})
  set_target_properties(${name} PROPERTIES PREFIX "" CXX_VISIBILITY_PRESET hidden LIBRARY_OUTPUT_DIRECTORY ${SAR_TEST_PLUGIN_DIR})
  target_link_libraries(${name} PRIVATE sar::plugins sar_build_flags nlohmann_json::nlohmann_json)
endfunction()
sar_test_plugin(faulty_detector plugins/faulty_detector.cpp)
sar_test_plugin(contract_platform plugins/contract_platform.cpp)
sar_test_plugin(bad_version plugins/broken_plugins.cpp)
target_compile_definitions(bad_version PRIVATE BROKEN_KIND=1)
sar_test_plugin(null_function plugins/broken_plugins.cpp)
target_compile_definitions(null_function PRIVATE BROKEN_KIND=2)
sar_test_plugin(no_entry plugins/broken_plugins.cpp)
target_compile_definitions(no_entry PRIVATE BROKEN_KIND=0)

# Built against the frozen ABI-1 header, not plugins/api: plugins as they were before ABI 2.
function(sar_abi1_plugin name kind)
  add_library(${name} MODULE plugins/abi1_plugins.cpp)
  set_target_properties(${name} PROPERTIES PREFIX "" CXX_VISIBILITY_PRESET hidden LIBRARY_OUTPUT_DIRECTORY ${SAR_TEST_PLUGIN_DIR})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/plugins/abi1)
  target_compile_definitions(${name} PRIVATE ABI1_KIND=${kind})
  target_link_libraries(${name} PRIVATE sar_build_flags)
endfunction()
sar_abi1_plugin(abi1_platform 1)
sar_abi1_plugin(abi1_detector 2)

sar_add_test(executive_tests LABEL executive
  SOURCES abi_test.cpp cli_test.cpp fleet_processes_test.cpp hostile_test.cpp mission_test.cpp operator_files_test.cpp
    replay_test.cpp
  LIBS sar::db sar::flight sar::tools sar::executive nlohmann_json::nlohmann_json opencv_imgcodecs opencv_imgproc opencv_videoio sqlite3 pugixml)
# The CoT sender's rule (one body, one marker) is tested directly.
target_include_directories(executive_tests PRIVATE ${CMAKE_SOURCE_DIR}/executive/src)
target_compile_definitions(executive_tests PRIVATE SAR_BINARY="$<TARGET_FILE:sar>"
  SAR_TEST_PLUGIN_DIR="${SAR_TEST_PLUGIN_DIR}" SAR_PLUGIN_DIR="${SAR_PLUGIN_DIR}")
add_dependencies(executive_tests sar sar-onboard faulty_detector contract_platform bad_version null_function no_entry abi1_platform abi1_detector)
