set(accel_SOURCES cell_rows.cpp minmax_octree.cpp)
