# The module table of docs/architecture.md, checked over src/, tools/ and include/saddle/.
saddle_add_test(test_layering layering_test.cpp)
target_compile_definitions(test_layering PRIVATE SADDLE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
