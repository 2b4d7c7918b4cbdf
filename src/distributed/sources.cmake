set(distributed_SOURCES distributed.cpp split.cpp)
