# Tests of src/core.
saddle_add_test(test_core_volume test_volume_access.cpp)
# Further groups live in their own .cmake files so that groups can be added without touching
# this one.
file(GLOB core_test_groups ${CMAKE_CURRENT_SOURCE_DIR}/*.cmake)
foreach(group ${core_test_groups})
  include(${group})
endforeach()
