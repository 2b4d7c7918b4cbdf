# cmake -DBIN=<build tree> -DSRC=<consumer sources> -DPREFIX=<install prefix> -DWORK=<scratch>
#       [-DCONFIG=..] [-DGENERATOR=..] [-DCXX=..] [-DSANITIZE=..] -P run_consumer.cmake
#
# 1. installs BIN into a fresh PREFIX, 2. configures and builds the consumer against PREFIX
# only, 3. runs the consumer and the installed saddle program. Any failing step fails the test.
foreach(var BIN SRC PREFIX WORK)
  if(NOT DEFINED ${var})
    message(FATAL_ERROR "run_consumer.cmake: -D${var}=... is required")
  endif()
endforeach()
if(NOT CONFIG)
  set(CONFIG Release)
endif()

function(run_step what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE status OUTPUT_VARIABLE out ERROR_VARIABLE out)
  if(NOT status EQUAL 0)
    message(FATAL_ERROR "${what} failed (${status}):\n${out}")
  endif()
  message(STATUS "${what}: ok")
endfunction()

# A stale prefix could hide a file the install rules forgot.
file(REMOVE_RECURSE "${PREFIX}" "${WORK}")
run_step("install" ${CMAKE_COMMAND} --install "${BIN}" --prefix "${PREFIX}" --config "${CONFIG}")

# What README.md ("Installing") says the install puts under the prefix (LIBDIR: the build's
# CMAKE_INSTALL_LIBDIR, "lib" unless configured for /usr).
if(NOT LIBDIR)
  set(LIBDIR lib)
endif()
foreach(file bin/saddle
             include/saddle/error.hpp include/saddle/volume.hpp include/saddle/mesh.hpp
             include/saddle/io.hpp include/saddle/extract.hpp include/saddle/verify.hpp
             ${LIBDIR}/cmake/saddle/saddleConfig.cmake
             ${LIBDIR}/cmake/saddle/saddleConfigVersion.cmake
             ${LIBDIR}/cmake/saddle/saddleTargets.cmake)
  if(NOT EXISTS "${PREFIX}/${file}")
    message(FATAL_ERROR "the install did not write ${file} under ${PREFIX}")
  endif()
endforeach()
if(NOT EXISTS "${PREFIX}/${LIBDIR}/libsaddle.a" AND NOT EXISTS "${PREFIX}/${LIBDIR}/libsaddle.so")
  message(FATAL_ERROR "the install did not write ${LIBDIR}/libsaddle.a (or .so) under ${PREFIX}")
endif()

set(configure_args -S "${SRC}" -B "${WORK}" "-DCMAKE_PREFIX_PATH=${PREFIX}"
                   "-DCMAKE_BUILD_TYPE=${CONFIG}")
if(GENERATOR)
  list(APPEND configure_args -G "${GENERATOR}")
endif()
if(CXX)
  list(APPEND configure_args "-DCMAKE_CXX_COMPILER=${CXX}")
endif()
# A sanitized static library needs the sanitizer runtime at link time.
if(SANITIZE)
  list(APPEND configure_args "-DCMAKE_EXE_LINKER_FLAGS=-fsanitize=${SANITIZE}")
endif()
run_step("configure consumer" ${CMAKE_COMMAND} ${configure_args})
run_step("build consumer" ${CMAKE_COMMAND} --build "${WORK}" --config "${CONFIG}")

find_program(consumer NAMES saddle_consumer PATHS "${WORK}" "${WORK}/${CONFIG}" NO_DEFAULT_PATH)
if(NOT consumer)
  message(FATAL_ERROR "the consumer was built but saddle_consumer is not in ${WORK}")
endif()
run_step("run consumer" "${consumer}")
run_step("run installed saddle --version" "${PREFIX}/bin/saddle" --version)

# The installed program reads DICOM through the reader module installed in <libdir>/saddle
# (src/io/reader_modules.cpp: the folder relative to its own), not through the build tree's,
# also when started by a bare name found on PATH.
foreach(module saddle_io_tiff saddle_io_hdf5 saddle_io_dicom)
  if(NOT EXISTS "${PREFIX}/${LIBDIR}/saddle/${module}.so")
    message(FATAL_ERROR "the install did not write ${LIBDIR}/saddle/${module}.so under ${PREFIX}")
  endif()
endforeach()
execute_process(COMMAND ${CMAKE_COMMAND} -E env LD_DEBUG=files "PATH=${PREFIX}/bin:$ENV{PATH}"
                        saddle info "${SRC}/../../data/dicom/rtdose.dcm"
                RESULT_VARIABLE status OUTPUT_VARIABLE out ERROR_VARIABLE err)
file(REAL_PATH "${PREFIX}/${LIBDIR}/saddle/saddle_io_dicom.so" installed_module)
string(FIND "${err}" "file=${installed_module} " at)
if(NOT status EQUAL 0 OR at EQUAL -1)
  message(FATAL_ERROR "the installed saddle did not read a DICOM file through ${installed_module} "
                      "(exit ${status}):\n${out}")
endif()

# A moved prefix keeps working: the modules are found from the program's folder.
set(moved "${PREFIX}-moved")
file(REMOVE_RECURSE "${moved}")
file(RENAME "${PREFIX}" "${moved}")
execute_process(COMMAND ${CMAKE_COMMAND} -E env LD_DEBUG=files
                        "${moved}/bin/saddle" info "${SRC}/../../data/volumes/tiff/bucky_i8.tif"
                RESULT_VARIABLE status OUTPUT_VARIABLE out ERROR_VARIABLE err)
file(RENAME "${moved}" "${PREFIX}")
string(FIND "${err}" "file=${moved}/${LIBDIR}/saddle/saddle_io_tiff.so " at)
if(NOT status EQUAL 0 OR at EQUAL -1)
  message(FATAL_ERROR "the saddle of a moved prefix did not read TIFF through its own module (exit ${status}):\n${out}")
endif()
