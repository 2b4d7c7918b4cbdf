# The library: one target built from every module's sources. Each module lists its own
# sources in <module>/sources.cmake (explicit lists, no globbing).
set(SADDLE_SOURCES)
foreach(module core io cases topology assembly accel measure extract verify)
  include(${CMAKE_CURRENT_SOURCE_DIR}/${module}/sources.cmake)
  foreach(src IN LISTS ${module}_SOURCES)
    list(APPEND SADDLE_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/${module}/${src})
  endforeach()
endforeach()

# The case tables are derived by code at build time (src/cases/triangulation.cpp).
add_executable(saddle_gen_tables cases/gen_tables.cpp cases/triangulation.cpp)
target_include_directories(saddle_gen_tables PRIVATE ${PROJECT_SOURCE_DIR}/src ${PROJECT_SOURCE_DIR}/include)
add_custom_command(OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/generated/case_tables.inc
  COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_CURRENT_BINARY_DIR}/generated
  COMMAND saddle_gen_tables ${CMAKE_CURRENT_BINARY_DIR}/generated/case_tables.inc
  DEPENDS saddle_gen_tables
  COMMENT "Generating the case tables")

# The translation units that use CGAL (exact predicates: verify's self-intersection check,
# the extractor's embedding check), listed by each module as <module>_EXACT_SOURCES, are an
# object library: CGAL's compile flags (-frounding-math) stay on those files, and only its
# link dependencies (GMP, MPFR) reach the library.
set(SADDLE_EXACT_SOURCES)
foreach(module topology verify)
  foreach(src IN LISTS ${module}_EXACT_SOURCES)
    list(APPEND SADDLE_EXACT_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/${module}/${src})
  endforeach()
endforeach()
add_library(saddle_exact OBJECT ${SADDLE_EXACT_SOURCES})
saddle_warnings(saddle_exact)
target_include_directories(saddle_exact PRIVATE ${PROJECT_SOURCE_DIR}/src ${PROJECT_SOURCE_DIR}/include)
target_link_libraries(saddle_exact PRIVATE CGAL::CGAL fmt::fmt)
set_target_properties(saddle_exact PROPERTIES POSITION_INDEPENDENT_CODE ON)

add_library(saddle ${SADDLE_SOURCES} $<TARGET_OBJECTS:saddle_exact> ${CMAKE_CURRENT_BINARY_DIR}/generated/case_tables.inc)
add_library(saddle::saddle ALIAS saddle)
saddle_warnings(saddle)
target_include_directories(saddle
  PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${PROJECT_SOURCE_DIR}/src ${CMAKE_CURRENT_BINARY_DIR}/generated ${NIFTI1_INCLUDE_DIR})
target_compile_definitions(saddle PUBLIC SADDLE_VERSION_STRING="${PROJECT_VERSION}")
target_link_libraries(saddle
  PUBLIC Threads::Threads
  PRIVATE fmt::fmt TBB::tbb ZLIB::ZLIB pugixml::pugixml nlohmann_json::nlohmann_json $<LINK_ONLY:CGAL::CGAL>
          TIFF::TIFF HDF5::HDF5 gdcmMSFF)
set_target_properties(saddle PROPERTIES POSITION_INDEPENDENT_CODE ON)

# The distributed run (saddle/distributed.hpp), only with -DSADDLE_MPI=ON: a library of its
# own, which the program links, so that the package and every other user of libsaddle need
# no MPI. MPI is linked privately.
if(SADDLE_MPI)
  include(${CMAKE_CURRENT_SOURCE_DIR}/distributed/sources.cmake)
  list(TRANSFORM distributed_SOURCES PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/distributed/)
  add_library(saddle_distributed STATIC ${distributed_SOURCES})
  add_library(saddle::distributed ALIAS saddle_distributed)
  saddle_warnings(saddle_distributed)
  target_include_directories(saddle_distributed PRIVATE ${PROJECT_SOURCE_DIR}/src)
  target_link_libraries(saddle_distributed PUBLIC saddle::saddle PRIVATE MPI::MPI_C fmt::fmt)
  # mpi.h, included from C++, would otherwise pull in the deprecated C++ bindings, which need
  # their own library.
  target_compile_definitions(saddle_distributed PRIVATE OMPI_SKIP_MPICXX=1 MPICH_SKIP_MPICXX=1)
endif()
