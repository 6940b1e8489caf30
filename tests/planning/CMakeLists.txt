sar_add_test(planning_tests LABEL planning
  SOURCES scan_test.cpp delivery_test.cpp path_test.cpp files_test.cpp
  LIBS sar::planning sar::tools)
