set(core_SOURCES error.cpp volume.cpp demo_volume.cpp)
