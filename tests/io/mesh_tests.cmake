# Mesh readers and writers and the atomic output file. Fixtures: tests/data/meshes (see
# make_fixtures.py there); fuzzer findings: tests/data/meshes/fuzz.
saddle_add_test(test_mesh_io
  ${CMAKE_CURRENT_LIST_DIR}/test_mesh_write.cpp
  ${CMAKE_CURRENT_LIST_DIR}/test_mesh_read.cpp
  ${CMAKE_CURRENT_LIST_DIR}/test_mesh_errors.cpp
  ${CMAKE_CURRENT_LIST_DIR}/test_mesh_atomic.cpp
  ${CMAKE_CURRENT_LIST_DIR}/test_output_destination.cpp
  ${CMAKE_CURRENT_LIST_DIR}/test_mesh_not_regular.cpp)

# The write-only formats (VTP, GLB), checked by independent readers of their specifications.
saddle_add_test(test_mesh_export
  ${CMAKE_CURRENT_LIST_DIR}/test_mesh_export.cpp
  ${CMAKE_CURRENT_LIST_DIR}/mesh_export_checks.cpp)
target_link_libraries(test_mesh_export PRIVATE pugixml::pugixml ZLIB::ZLIB)
