set(measure_SOURCES measure.cpp)
