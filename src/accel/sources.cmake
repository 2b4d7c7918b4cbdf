set(accel_SOURCES minmax_octree.cpp)
