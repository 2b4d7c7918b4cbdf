# The distributed run (src/distributed). The cut is plain code, tested in every build; the
# runs under mpirun only where the build has MPI (-DSADDLE_MPI=ON), and are otherwise
# reported as skipped, with the reason.
saddle_add_test(distributed_split_test split_test.cpp ${PROJECT_SOURCE_DIR}/src/distributed/split.cpp)

if(SADDLE_MPI)
  # cli_runner.cpp starts SADDLE_CLI_PATH: here /usr/bin/env, so that a test can run mpirun or
  # the plain program alike.
  add_executable(distributed_cli_test distributed_cli_test.cpp distributed_split_test.cpp
                 ${PROJECT_SOURCE_DIR}/tests/cli/cli_runner.cpp)
  saddle_warnings(distributed_cli_test)
  target_include_directories(distributed_cli_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  target_link_libraries(distributed_cli_test PRIVATE GTest::gtest GTest::gtest_main nlohmann_json::nlohmann_json)
  target_compile_definitions(distributed_cli_test PRIVATE
    SADDLE_TEST_DATA="${PROJECT_SOURCE_DIR}/tests/data"
    SADDLE_CLI_PATH="/usr/bin/env"
    SADDLE_PROGRAM="$<TARGET_FILE:saddle_cli>"
    MPIEXEC="${MPIEXEC_EXECUTABLE}")
  add_dependencies(distributed_cli_test saddle_cli)
  # CI runs as root, which Open MPI refuses unless told. The tests are listed from the source
  # (gtest_discover_tests would split the two variables of the ENVIRONMENT list apart).
  gtest_add_tests(TARGET distributed_cli_test SOURCES distributed_cli_test.cpp distributed_split_test.cpp
                  TEST_LIST distributed_cli_tests)
  set_tests_properties(${distributed_cli_tests} PROPERTIES TIMEOUT 300
                       ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1")
else()
  add_test(NAME distributed_cli_test
           COMMAND sh -c "echo 'skipped: the mpirun tests need a build configured with -DSADDLE_MPI=ON'; exit 77")
  set_tests_properties(distributed_cli_test PROPERTIES SKIP_RETURN_CODE 77)
endif()
