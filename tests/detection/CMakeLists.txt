sar_add_test(detection_tests LABEL detection
  SOURCES
    classifier_test.cpp
    detector_test.cpp
    parameters_test.cpp
    region_model_test.cpp
    saliency_test.cpp
    thermal_test.cpp
  LIBS sar::detection sar::sim sar::tools opencv_imgcodecs)
