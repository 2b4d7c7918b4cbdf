include(${CMAKE_CURRENT_LIST_DIR}/volume_tests.cmake OPTIONAL)
include(${CMAKE_CURRENT_LIST_DIR}/mesh_tests.cmake OPTIONAL)
saddle_add_test(test_io_progress test_io_progress.cpp)
include(${CMAKE_CURRENT_LIST_DIR}/dicom_tests.cmake)
