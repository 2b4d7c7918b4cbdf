# End-to-end tests of the saddle program: each test runs the built binary in its own directory.
saddle_add_test(cli_test
  cli_runner.cpp
  cli_basics_test.cpp
  cli_extract_test.cpp
  cli_info_test.cpp
  cli_verify_test.cpp
  cli_outputs_test.cpp
  cli_streams_test.cpp
  cli_errors_test.cpp
  cli_output_options_test.cpp
  cli_world_frame_test.cpp
  cli_smooth_test.cpp
  cli_volume_formats_test.cpp)
# The tests run the program, so building them must build it too.
add_dependencies(cli_test saddle_cli)

# One threshold by a plain scan, several through the octree: the same bytes either way.
saddle_add_test(cli_oneshot_test cli_runner.cpp cli_oneshot_test.cpp)
add_dependencies(cli_oneshot_test saddle_cli)

# Closed solids, component filters and measures (extract --closed ..., verify --closed, info MESH).
saddle_add_test(cli_solids_test cli_runner.cpp cli_solids_test.cpp)
add_dependencies(cli_solids_test saddle_cli)
# DICOM input: the tests write their series with GDCM (tests/io/dicom_writer.hpp).
saddle_add_test(cli_dicom_test cli_runner.cpp cli_dicom_test.cpp)
target_link_libraries(cli_dicom_test PRIVATE gdcmMSFF)
add_dependencies(cli_dicom_test saddle_cli)

# The README's examples, run as printed (it reads README.md from the source tree).
saddle_add_test(cli_readme_test cli_runner.cpp cli_readme_test.cpp)
target_compile_definitions(cli_readme_test PRIVATE SADDLE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(cli_readme_test saddle_cli)

# The progress bar's frames, compiled from the program's own source.
saddle_add_test(cli_progress_test progress_render_test.cpp ${PROJECT_SOURCE_DIR}/tools/progress.cpp
                ${PROJECT_SOURCE_DIR}/tools/console.cpp)
target_include_directories(cli_progress_test PRIVATE ${PROJECT_SOURCE_DIR}/tools)
target_link_libraries(cli_progress_test PRIVATE CLI11::CLI11)

# Every mesh format on standard output, with the VTP and GLB checkers of tests/io.
saddle_add_test(cli_mesh_stdout_test cli_runner.cpp cli_mesh_stdout_test.cpp
                ${PROJECT_SOURCE_DIR}/tests/io/mesh_export_checks.cpp)
target_link_libraries(cli_mesh_stdout_test PRIVATE pugixml::pugixml ZLIB::ZLIB)
add_dependencies(cli_mesh_stdout_test saddle_cli)

# Extraction in slabs (--memory-limit): the in-memory bytes, the refusals, the automatic choice;
# and, in an executable of its own so that its children's peak memory is the test's alone, the
# peak resident memory of a volume larger than the limit.
saddle_add_test(cli_stream_test cli_runner.cpp cli_stream_test.cpp)
add_dependencies(cli_stream_test saddle_cli)
saddle_add_test(cli_stream_memory_test cli_runner.cpp cli_stream_memory_test.cpp)
add_dependencies(cli_stream_memory_test saddle_cli)
saddle_add_test(cli_stream_split_test cli_runner.cpp cli_stream_split_test.cpp)
add_dependencies(cli_stream_split_test saddle_cli)
# The faces held in memory and written once where the limit leaves room, spooled beyond it.
saddle_add_test(cli_stream_hold_test cli_runner.cpp cli_stream_hold_test.cpp)
add_dependencies(cli_stream_hold_test saddle_cli)

# verify --memory-limit: same report under a limit that covers the need, exit 4 with the minimum.
saddle_add_test(cli_verify_memory_test cli_runner.cpp cli_verify_memory_test.cpp)
add_dependencies(cli_verify_memory_test saddle_cli)
# saddle verify --memory-limit in slabs: peak resident memory under the limit, the same report.
saddle_add_test(cli_verify_stream_test cli_runner.cpp cli_verify_stream_test.cpp)
add_dependencies(cli_verify_stream_test saddle_cli)
saddle_add_test(cli_verify_broken_stream_test cli_runner.cpp cli_verify_broken_stream_test.cpp)
add_dependencies(cli_verify_broken_stream_test saddle_cli)
# verify --memory-limit and the mesh it holds whole: the refusal naming the mesh's size, and the
# chunked mesh readers under a limit.
saddle_add_test(cli_verify_mesh_limit_test cli_runner.cpp cli_verify_mesh_limit_test.cpp)
add_dependencies(cli_verify_mesh_limit_test saddle_cli)
saddle_add_test(cli_verify_spill_test cli_runner.cpp cli_verify_spill_test.cpp)
add_dependencies(cli_verify_spill_test saddle_cli)

# The TIFF, HDF5 and DICOM reader modules, loaded on first use (src/io/reader_modules.cpp).
saddle_add_test(cli_reader_modules_test cli_runner.cpp cli_reader_modules_test.cpp)
add_dependencies(cli_reader_modules_test saddle_cli)
file(RELATIVE_PATH module_relative_dir ${CMAKE_INSTALL_FULL_BINDIR} ${CMAKE_INSTALL_FULL_LIBDIR}/saddle)
target_compile_definitions(cli_reader_modules_test PRIVATE SADDLE_TEST_MODULE_RELATIVE_DIR="${module_relative_dir}")
# verify --memory-limit with OFF, OBJ and GLB meshes spilled to disk: the in-memory report and errors.
saddle_add_test(cli_verify_spill_formats_test cli_runner.cpp cli_verify_spill_formats_test.cpp)
add_dependencies(cli_verify_spill_formats_test saddle_cli)
saddle_add_test(cli_verify_spill_formats_memory_test cli_runner.cpp cli_verify_spill_formats_memory_test.cpp)
add_dependencies(cli_verify_spill_formats_memory_test saddle_cli)
