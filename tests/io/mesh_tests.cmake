# Mesh readers and writers and the atomic output file. Fixtures: tests/data/meshes (see
# make_fixtures.py there); fuzzer findings: tests/data/meshes/fuzz.
saddle_add_test(test_mesh_io
  ${CMAKE_CURRENT_LIST_DIR}/test_mesh_write.cpp
  ${CMAKE_CURRENT_LIST_DIR}/test_mesh_read.cpp
  ${CMAKE_CURRENT_LIST_DIR}/test_mesh_errors.cpp
  ${CMAKE_CURRENT_LIST_DIR}/test_mesh_atomic.cpp
  ${CMAKE_CURRENT_LIST_DIR}/test_output_destination.cpp
  ${CMAKE_CURRENT_LIST_DIR}/test_mesh_not_regular.cpp)

# VTP and GLB: written files checked by independent readers of their specifications, and
# saddle's own readers of both on saddle's and VTK's files.
saddle_add_test(test_mesh_export
  ${CMAKE_CURRENT_LIST_DIR}/test_mesh_export.cpp
  ${CMAKE_CURRENT_LIST_DIR}/test_mesh_export_read.cpp
  ${CMAKE_CURRENT_LIST_DIR}/mesh_export_checks.cpp)
target_link_libraries(test_mesh_export PRIVATE pugixml::pugixml ZLIB::ZLIB)

# The same files read back by VTK's own readers (Debian: python3-vtk9, which installs for the
# system interpreter, hence /usr/bin/python3 first). Without VTK the test reports itself
# skipped (exit 77) with the reason.
find_program(SADDLE_VTK_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT SADDLE_VTK_PYTHON)
  find_program(SADDLE_VTK_PYTHON NAMES python3)
endif()
if(SADDLE_VTK_PYTHON)
  add_test(NAME vtk_readback
           COMMAND ${SADDLE_VTK_PYTHON} ${CMAKE_CURRENT_LIST_DIR}/vtk_readback.py
                   $<TARGET_FILE:saddle_cli> ${PROJECT_SOURCE_DIR}/tests/data)
  set_tests_properties(vtk_readback PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120)
endif()

# The PLY record encoders that every PLY writer shares (src/io/mesh_encode.hpp).
saddle_add_test(test_mesh_encode ${CMAKE_CURRENT_LIST_DIR}/test_mesh_encode.cpp)

# The readers through chunks of every size give what one chunk of the whole file gives.
saddle_add_test(test_mesh_chunked_read ${CMAKE_CURRENT_LIST_DIR}/test_mesh_chunked_read.cpp)

# PlyPassReader (a PLY read in passes, never held) hands out what read_mesh reads.
saddle_add_test(test_ply_passes ${CMAKE_CURRENT_LIST_DIR}/test_ply_passes.cpp)

# MeshPassReader (PLY, OFF and OBJ read in passes, never held) hands out what read_mesh reads.
saddle_add_test(test_mesh_passes ${CMAKE_CURRENT_LIST_DIR}/test_mesh_passes.cpp)
