find_package(GTest REQUIRED)
include(GoogleTest)

# saddle_add_test(NAME src...) — one GoogleTest executable, registered with ctest.
function(saddle_add_test name)
  add_executable(${name} ${ARGN})
  saddle_warnings(${name})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/src ${PROJECT_SOURCE_DIR}/tests)
  target_link_libraries(${name} PRIVATE saddle::saddle GTest::gtest GTest::gtest_main fmt::fmt
                                        nlohmann_json::nlohmann_json)
  target_compile_definitions(${name} PRIVATE
    SADDLE_TEST_DATA="${PROJECT_SOURCE_DIR}/tests/data"
    SADDLE_CLI_PATH="$<TARGET_FILE:saddle_cli>")
  # The library loads its TIFF, HDF5 and DICOM readers from the modules at run time.
  add_dependencies(${name} saddle_reader_modules)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900)
endfunction()

# One folder per module of src/ that has tests (same name), then the program, the installed
# package and the module table (docs/architecture.md).
foreach(suite core io cases topology assembly accel measure extract verify distributed cli package architecture)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${suite}/CMakeLists.txt)
    add_subdirectory(${suite})
  endif()
endforeach()
