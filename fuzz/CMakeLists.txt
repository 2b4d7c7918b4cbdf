# libFuzzer targets (clang only): one executable per volume reader family, and the mesh reader
# target once per mesh format. Configure a separate build for them:
#   cmake -S . -B build-fuzz -G Ninja -DCMAKE_CXX_COMPILER=clang++ -DSADDLE_BUILD_FUZZERS=ON \
#         -DSADDLE_BUILD_TESTS=OFF
# and run e.g. build-fuzz/fuzz/fuzz_volume_nrrd fuzz/corpus/nrrd -max_total_time=120.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "SADDLE_BUILD_FUZZERS needs clang's libFuzzer: configure with -DCMAKE_CXX_COMPILER=clang++")
endif()

# tiff, hdf5 and analyze seed from tests/data/volumes/{tiff,hdf5,nifti2} (fuzz/corpus/<family>).
# The library is what is being fuzzed: give it coverage instrumentation and AddressSanitizer.
set(saddle_fuzz_flags -fsanitize=fuzzer-no-link,address -fno-omit-frame-pointer)
target_compile_options(saddle PRIVATE ${saddle_fuzz_flags})
foreach(module IN LISTS SADDLE_READER_MODULES)
  target_compile_options(${module} PRIVATE ${saddle_fuzz_flags})
endforeach()

function(saddle_add_fuzzer name source)
  add_executable(${name} ${source})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/src ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer,address -fno-omit-frame-pointer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address)
  target_link_libraries(${name} PRIVATE saddle::saddle)
  add_dependencies(${name} saddle_reader_modules)
endfunction()

foreach(family raw nrrd metaimage vtk_legacy vti nifti tiff hdf5 analyze dicom)
  saddle_add_fuzzer(fuzz_volume_${family} fuzz_volume_${family}.cpp)
endforeach()

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_mesh_read.cpp)
  foreach(format ply obj stl off vtp glb)
    saddle_add_fuzzer(fuzz_mesh_${format} fuzz_mesh_read.cpp)
    target_compile_definitions(fuzz_mesh_${format} PRIVATE SADDLE_FUZZ_MESH_EXTENSION=".${format}")
  endforeach()
  saddle_add_fuzzer(fuzz_mesh_any fuzz_mesh_read.cpp)
endif()
