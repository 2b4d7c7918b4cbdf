# VolumeView: validation, statistics and the NaN/Inf scan through strides.
saddle_add_test(core_volume_view_test ${CMAKE_CURRENT_LIST_DIR}/test_volume_view.cpp)
