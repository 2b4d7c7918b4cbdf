include(${CMAKE_CURRENT_LIST_DIR}/volume_tests.cmake OPTIONAL)
include(${CMAKE_CURRENT_LIST_DIR}/mesh_tests.cmake OPTIONAL)
