# Benchmarks (not part of the test suite). The peer comparison needs Debian's libvtk9-dev;
# without it saddle_bench still times saddle's own methods.
find_package(VTK 9 QUIET COMPONENTS FiltersCore CommonCore CommonDataModel)
add_executable(saddle_bench peers.cpp)
saddle_warnings(saddle_bench)
target_include_directories(saddle_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(saddle_bench PRIVATE saddle::saddle fmt::fmt CLI11::CLI11)
if(VTK_FOUND)
  add_library(saddle_bench_vtk STATIC vtk_peers.cpp)
  set_target_properties(saddle_bench_vtk PROPERTIES CXX_STANDARD 17)
  target_link_libraries(saddle_bench_vtk PRIVATE ${VTK_LIBRARIES})
  vtk_module_autoinit(TARGETS saddle_bench_vtk MODULES ${VTK_LIBRARIES})
  target_link_libraries(saddle_bench PRIVATE saddle_bench_vtk ${VTK_LIBRARIES})
  target_compile_definitions(saddle_bench PRIVATE SADDLE_BENCH_HAVE_VTK)
  message(STATUS "saddle_bench: comparing against VTK ${VTK_VERSION}")
else()
  message(STATUS "saddle_bench: VTK not found, peers disabled")
endif()

# Verify throughput on white noise (or on a given mesh).
add_executable(bench_verify bench_verify.cpp)
saddle_warnings(bench_verify)
target_link_libraries(bench_verify PRIVATE saddle::saddle)

# The extraction kernel alone, for callgrind, and a digest of its meshes over a fixed matrix of
# volumes and options (a pure speed-up of the kernel leaves the digests unchanged).
add_executable(kernel_probe kernel_probe.cpp)
saddle_warnings(kernel_probe)
target_include_directories(kernel_probe PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(kernel_probe PRIVATE saddle::saddle fmt::fmt CLI11::CLI11)
