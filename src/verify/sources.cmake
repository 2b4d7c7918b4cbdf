# The verify module: independent mesh and topology checks (see include/saddle/verify.hpp).
set(verify_SOURCES
  cell_topology.cpp
  sample_grid.cpp
  vertex_classify.cpp
  mesh_hygiene.cpp
  cell_pieces.cpp
  crossings.cpp
  cell_checks.cpp
  geometry.cpp
  report.cpp
  verify_mesh.cpp
  verify_streaming.cpp
  closed_checks.cpp)
# Compiled on its own with CGAL's flags (-frounding-math), which the other files must not get.
set(verify_EXACT_SOURCES self_intersections.cpp)
