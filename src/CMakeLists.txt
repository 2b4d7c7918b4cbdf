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
          ${CMAKE_DL_LIBS})
set_target_properties(saddle PROPERTIES POSITION_INDEPENDENT_CODE ON)

# The reader modules (io/reader_module.hpp): TIFF, HDF5 and DICOM are read by shared modules
# that the library loads on first use, so that a process reading none of them loads none of
# their libraries (bench/README.md, "Process start"). Each links the library statically
# (--exclude-libs keeps its copy private: it exports only its entry point) and is written to
# <build>/<libdir>/saddle, which is to the program in <build>/tools what <prefix>/<libdir>/saddle
# is to <prefix>/bin after `cmake --install`.
set(SADDLE_MODULE_BUILD_DIR ${PROJECT_BINARY_DIR}/${CMAKE_INSTALL_LIBDIR}/saddle)
set(SADDLE_MODULE_BUILD_DIR ${SADDLE_MODULE_BUILD_DIR} PARENT_SCOPE)
file(RELATIVE_PATH module_relative_dir ${CMAKE_INSTALL_FULL_BINDIR} ${CMAKE_INSTALL_FULL_LIBDIR}/saddle)
set_property(SOURCE ${CMAKE_CURRENT_SOURCE_DIR}/io/reader_modules.cpp APPEND PROPERTY COMPILE_DEFINITIONS
  SADDLE_MODULE_RELATIVE_DIR="${module_relative_dir}"
  SADDLE_MODULE_BUILD_DIR="${SADDLE_MODULE_BUILD_DIR}"
  SADDLE_MODULE_INSTALL_DIR="${CMAKE_INSTALL_FULL_LIBDIR}/saddle")
set(SADDLE_READER_MODULES)
foreach(format tiff hdf5 dicom)
  set(target saddle_io_${format})
  list(TRANSFORM io_module_${format}_SOURCES PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/io/ OUTPUT_VARIABLE sources)
  add_library(${target} MODULE ${sources})
  saddle_warnings(${target})
  target_include_directories(${target} PRIVATE ${PROJECT_SOURCE_DIR}/src)
  set_target_properties(${target} PROPERTIES
    PREFIX ""
    LIBRARY_OUTPUT_DIRECTORY ${SADDLE_MODULE_BUILD_DIR}
    CXX_VISIBILITY_PRESET hidden
    VISIBILITY_INLINES_HIDDEN ON)
  target_link_options(${target} PRIVATE -Wl,--exclude-libs,ALL -Wl,--as-needed)
  target_link_libraries(${target} PRIVATE saddle fmt::fmt)
  list(APPEND SADDLE_READER_MODULES ${target})
endforeach()
target_link_libraries(saddle_io_tiff PRIVATE TIFF::TIFF)
target_link_libraries(saddle_io_hdf5 PRIVATE HDF5::HDF5)
target_link_libraries(saddle_io_dicom PRIVATE gdcmMSFF)
# Whatever links the library needs the modules built: `cmake --build build --target X`.
add_custom_target(saddle_reader_modules DEPENDS ${SADDLE_READER_MODULES})
set(SADDLE_READER_MODULES ${SADDLE_READER_MODULES} PARENT_SCOPE)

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
