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
  volume_tiff.cpp
  volume_hdf5.cpp
  volume_stdin.cpp
  slab_source_stub.cpp

  volume_dicom.cpp
  dicom_stack.cpp)
