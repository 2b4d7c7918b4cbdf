# saddle::printable and the escaping every saddle::Error applies to its parts.
saddle_add_test(core_error_test ${CMAKE_CURRENT_LIST_DIR}/test_error_printable.cpp)
