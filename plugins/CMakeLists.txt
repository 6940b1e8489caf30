# sar::plugins: the ABI header (the only thing the executive and the plugins share) and the two
# plugins, each a MODULE with hidden visibility (only sar_plugin_entry is exported). They land in
# lib/sar/plugins beside bin/, the one directory the executive loads from by default.
add_library(sar_plugins_api INTERFACE)
add_library(sar::plugins ALIAS sar_plugins_api)
target_include_directories(sar_plugins_api INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/api/include)

set(SAR_PLUGIN_DIR ${CMAKE_BINARY_DIR}/lib/sar/plugins CACHE INTERNAL "where the plugins are built")

function(sar_add_plugin name)
  add_library(${name} MODULE ${ARGN})
  set_target_properties(${name} PROPERTIES
    PREFIX "" C_VISIBILITY_PRESET hidden CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON
    LIBRARY_OUTPUT_DIRECTORY ${SAR_PLUGIN_DIR})
  target_link_libraries(${name} PRIVATE sar::plugins sar_build_flags)
  # Static parts linked into a plugin must not leak symbols either.
  target_link_options(${name} PRIVATE -Wl,--exclude-libs,ALL
    -Wl,--version-script=${CMAKE_CURRENT_SOURCE_DIR}/api/exports.map)
  # Unresolved symbols fail at link time, not at load; but clang's sanitizer runtimes live in
  # the executable only, so a sanitized module leaves theirs to the loader.
  if(NOT ((SAR_SANITIZE OR SAR_FUZZ) AND CMAKE_CXX_COMPILER_ID STREQUAL "Clang"))
    target_link_options(${name} PRIVATE -Wl,--no-undefined)
  endif()
endfunction()

sar_add_plugin(body_detector body_detector/body_detector.cpp)
target_link_libraries(body_detector PRIVATE sar::detection sar::db sar::geo)

sar_add_plugin(sim_platform sim_platform/sim_platform.cpp)
target_link_libraries(sim_platform PRIVATE sar::sim sar::geo)

sar_add_plugin(replay replay/replay_platform.cpp)
target_link_libraries(replay PRIVATE sar::flight sar::geo)
