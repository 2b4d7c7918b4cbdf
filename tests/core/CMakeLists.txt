# The core module: Volume.
saddle_add_test(test_core_volume test_volume_access.cpp)
