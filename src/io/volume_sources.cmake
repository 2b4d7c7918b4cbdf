# Volume readers: one file per format, the dispatcher, and the bounded byte access they share.
set(io_volume_SOURCES
  read_volume.cpp
  bytes_source.cpp
  read_progress.cpp
  volume_common.cpp
  volume_raw.cpp
  volume_nrrd.cpp
  volume_metaimage.cpp
  volume_vtk_legacy.cpp
  volume_vti.cpp
  volume_nifti.cpp
  volume_rescale.cpp
  volume_stdin.cpp
  slab_source.cpp
  volume_detect.cpp
  reader_modules.cpp
  dicom_stack.cpp)

# The readers whose libraries are large (libtiff, libhdf5, GDCM): one shared module each,
# loaded on first use (reader_module.hpp); read_progress_bridge.cpp is in every one.
set(io_module_tiff_SOURCES volume_tiff.cpp read_progress_bridge.cpp)
set(io_module_hdf5_SOURCES volume_hdf5.cpp read_progress_bridge.cpp)
set(io_module_dicom_SOURCES volume_dicom.cpp read_progress_bridge.cpp)
