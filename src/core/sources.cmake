set(core_SOURCES error.cpp volume.cpp frame.cpp demo_volume.cpp progress.cpp arenas.cpp memory.cpp)
