# Mesh readers and writers (one file per format) and the atomic output file they write through.
set(io_mesh_SOURCES
  atomic_file.cpp
  mesh_read.cpp
  mesh_write.cpp
  write_progress.cpp
  mesh_ply.cpp
  mesh_obj.cpp
  mesh_stl.cpp
  mesh_off.cpp
  mesh_vtp.cpp
  mesh_glb.cpp
  mesh_stream.cpp
  mesh_passes.cpp)
