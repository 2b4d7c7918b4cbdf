set(topology_SOURCES embedding.cpp)
