set(cases_SOURCES triangulation.cpp tables.cpp embed.cpp)
