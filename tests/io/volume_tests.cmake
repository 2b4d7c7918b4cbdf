# Volume reader tests: the real volumes of tests/data/real, hand-made fixtures per format, fuzz regressions.
saddle_add_test(test_volume_io
  ${CMAKE_CURRENT_LIST_DIR}/test_volume_real.cpp
  ${CMAKE_CURRENT_LIST_DIR}/test_volume_raw.cpp
  ${CMAKE_CURRENT_LIST_DIR}/test_volume_nrrd.cpp
  ${CMAKE_CURRENT_LIST_DIR}/test_volume_metaimage.cpp
  ${CMAKE_CURRENT_LIST_DIR}/test_volume_vtk.cpp
  ${CMAKE_CURRENT_LIST_DIR}/test_volume_nifti.cpp
  ${CMAKE_CURRENT_LIST_DIR}/test_volume_fuzz_regressions.cpp
  ${CMAKE_CURRENT_LIST_DIR}/test_volume_data_end.cpp)
# The data-end tests build their compressed fixtures with zlib.
target_link_libraries(test_volume_io PRIVATE ZLIB::ZLIB)
# Slab reading (open_slab_source) against read_volume, for every fixture and written encodings.
saddle_add_test(test_volume_slab ${CMAKE_CURRENT_LIST_DIR}/test_volume_slab.cpp)
target_link_libraries(test_volume_slab PRIVATE ZLIB::ZLIB)
target_include_directories(test_volume_slab PRIVATE ${NIFTI1_INCLUDE_DIR})

# Large stored-sample reads (pieces and huge-page advice of ByteSource::read_exact).
saddle_add_test(test_volume_large_read ${CMAKE_CURRENT_LIST_DIR}/test_volume_large_read.cpp)
