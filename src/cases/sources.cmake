set(cases_SOURCES triangulation.cpp)
