# The topology module: pure decisions from eight values (decide.hpp, header-only), and the
# exact embedding check of one cell's triangles.
set(topology_SOURCES embed.cpp)
# Compiled on its own with CGAL's flags (-frounding-math), which the other files must not get.
set(topology_EXACT_SOURCES embedding.cpp)
