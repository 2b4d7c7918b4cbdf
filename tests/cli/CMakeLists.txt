# End-to-end tests of the saddle program: each test runs the built binary in its own directory.
saddle_add_test(cli_test
  cli_runner.cpp
  cli_basics_test.cpp
  cli_extract_test.cpp
  cli_info_test.cpp
  cli_verify_test.cpp
  cli_world_frame_test.cpp)
# The tests run the program, so building them must build it too.
add_dependencies(cli_test saddle_cli)
