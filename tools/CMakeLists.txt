add_executable(saddle_cli
  main.cpp
  cli_common.cpp
  console.cpp
  output_guard.cpp
  cli_extract.cpp
  cli_info.cpp
  cli_measures.cpp
  cli_dicom.cpp
  cli_verify.cpp
  mesh_capabilities.cpp
  progress.cpp)
set_target_properties(saddle_cli PROPERTIES OUTPUT_NAME saddle)
saddle_warnings(saddle_cli)
target_link_libraries(saddle_cli PRIVATE saddle::saddle fmt::fmt CLI11::CLI11 nlohmann_json::nlohmann_json)
add_dependencies(saddle_cli saddle_reader_modules)
# Under mpirun (or srun), `saddle extract` runs distributed (tools/cli_distributed.cpp).
if(SADDLE_MPI)
  target_sources(saddle_cli PRIVATE cli_distributed.cpp)
  target_compile_definitions(saddle_cli PRIVATE SADDLE_MPI=1)
  target_link_libraries(saddle_cli PRIVATE saddle::distributed)
endif()
