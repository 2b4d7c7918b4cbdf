cmake_minimum_required(VERSION 3.25)
project(saddle VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Topologically correct isosurfaces from uniform samples")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(SADDLE_BUILD_TESTS "Build the test suite" ON)
option(SADDLE_BUILD_BENCH "Build the benchmarks (peer comparison needs libvtk9-dev)" OFF)
option(SADDLE_BUILD_FUZZERS "Build libFuzzer targets (clang only)" OFF)
option(SADDLE_BUILD_PYTHON "Build the Python package (python/, needs pybind11-dev, python3-dev, python3-numpy)" ON)
set(SADDLE_SANITIZE "" CACHE STRING "Sanitizers to build with, e.g. address,undefined")
# `mpirun -n P saddle extract ...` (src/distributed, docs/scaling.md): Open MPI's
# libopenmpi-dev and openmpi-bin, which scripts/install-deps.sh installs. Off: no MPI needed.
option(SADDLE_MPI "Build the distributed extraction (mpirun -n P saddle extract; needs an MPI library)" OFF)

include(GNUInstallDirs)
include(cmake/SaddleWarnings.cmake)

find_package(fmt REQUIRED)
find_package(TBB REQUIRED)
find_package(ZLIB REQUIRED)
find_package(pugixml REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)
# Debian 12's NIFTIConfig.cmake points at a library path that the package does not ship, so
# only the header layout (nifti1.h, from libnifti2-dev) is used, found directly.
find_path(NIFTI1_INCLUDE_DIR nifti1.h PATH_SUFFIXES nifti REQUIRED)
# TIFF stacks (libtiff-dev) and HDF5 datasets (libhdf5-dev, the C library only).
find_package(TIFF REQUIRED)
# FindHDF5 checks the C library with a C test program: C must be enabled for it.
enable_language(C)
find_package(HDF5 REQUIRED COMPONENTS C)
# DICOM (GDCM, linked privately: src/io/volume_dicom.cpp). Debian's GDCMConfig.cmake would look
# for VTK for its vtkgdcm bindings and add its include and link directories to every target;
# both are skipped, and only its imported targets (gdcmMSFF and what it needs) are used.
set(GDCM_SKIP_USE_VTK ON)
set(GDCM_USE_FILE_INCLUDED 1)
find_package(GDCM REQUIRED)
find_package(Threads REQUIRED)
# Exact (filtered) geometric predicates, header-only: verify's self-intersection check
# (src/verify/self_intersections.cpp) and the extractor's embedding check
# (src/topology/embedding.cpp), the only two translation units that include CGAL.
find_package(CGAL REQUIRED)
if(SADDLE_MPI)
  find_package(MPI REQUIRED COMPONENTS C)
endif()

if(SADDLE_SANITIZE)
  add_compile_options(-fsanitize=${SADDLE_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${SADDLE_SANITIZE})
endif()

add_subdirectory(src)
add_subdirectory(tools)

if(SADDLE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
# After enable_testing(): python/ registers the pytest suite with ctest.
if(SADDLE_BUILD_PYTHON)
  add_subdirectory(python)
endif()
if(SADDLE_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(SADDLE_BUILD_FUZZERS)
  add_subdirectory(fuzz)
endif()

# Install rules and the package config, so that find_package(saddle) works.
include(CMakePackageConfigHelpers)
install(TARGETS saddle EXPORT saddleTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS saddle_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# The reader modules, where the library looks for them (src/io/reader_modules.cpp).
install(TARGETS ${SADDLE_READER_MODULES} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/saddle)
# distributed.hpp belongs to the program's saddle_distributed library, not to the package.
install(DIRECTORY include/saddle DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} PATTERN distributed.hpp EXCLUDE)
install(EXPORT saddleTargets NAMESPACE saddle:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/saddle)
configure_package_config_file(cmake/saddleConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/saddleConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/saddle)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/saddleConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/saddleConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/saddleConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/saddle)
