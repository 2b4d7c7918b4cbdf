# The module table of docs/architecture.md, checked over src/, tools/ and include/saddle/.
saddle_add_test(test_layering layering_test.cpp)
target_compile_definitions(test_layering PRIVATE SADDLE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# Only the reader modules' sources include libtiff, HDF5 or GDCM (docs/architecture.md).
saddle_add_test(test_reader_module_boundary reader_modules_test.cpp)
target_compile_definitions(test_reader_module_boundary PRIVATE SADDLE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
