# Tests of src/core. Each group lives in its own .cmake file so that groups can be added
# without touching this one.
file(GLOB core_test_groups ${CMAKE_CURRENT_SOURCE_DIR}/*.cmake)
foreach(group ${core_test_groups})
  include(${group})
endforeach()
