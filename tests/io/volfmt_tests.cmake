# TIFF, HDF5, NIfTI-2/Analyze and standard-input readers: the tests write some of their inputs
# with libtiff and the HDF5 C API themselves.
saddle_add_test(test_volume_formats
  ${CMAKE_CURRENT_LIST_DIR}/test_volume_tiff.cpp
  ${CMAKE_CURRENT_LIST_DIR}/test_volume_hdf5.cpp
  ${CMAKE_CURRENT_LIST_DIR}/test_volume_nifti2.cpp
  ${CMAKE_CURRENT_LIST_DIR}/test_volume_stdin.cpp)
target_link_libraries(test_volume_formats PRIVATE TIFF::TIFF HDF5::HDF5 ZLIB::ZLIB)
