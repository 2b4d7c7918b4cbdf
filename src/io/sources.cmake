# Volume readers and mesh readers/writers keep separate lists.
include(${CMAKE_CURRENT_LIST_DIR}/volume_sources.cmake)
include(${CMAKE_CURRENT_LIST_DIR}/mesh_sources.cmake)
set(io_SOURCES ${io_volume_SOURCES} ${io_mesh_SOURCES} slab_source_stub.cpp)
