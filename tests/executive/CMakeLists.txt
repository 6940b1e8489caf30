sar_add_test(executive_tests LABEL executive
  SOURCES cli_test.cpp
  LIBS sar::db sar::tools nlohmann_json::nlohmann_json)
target_compile_definitions(executive_tests PRIVATE SAR_BINARY="$<TARGET_FILE:sar>")
add_dependencies(executive_tests sar)
target_compile_options(executive_tests PRIVATE -Wno-maybe-uninitialized)
