# The Python package: the extension saddle._saddle (pybind11, public headers only) and the
# pure-Python layer in saddle/, assembled under <build>/python so that PYTHONPATH=<build>/python
# imports the package straight from the build tree (ctest does; setup.py copies it from there).

# The interpreter must be the one whose NumPy the tests import: when none is named, take the
# first `python3` on PATH that has NumPy, then the system's (a version manager's shim on PATH
# may lack the system's NumPy).
if(NOT DEFINED Python3_EXECUTABLE)
  find_program(SADDLE_PATH_PYTHON3 NAMES python3 NO_CACHE)
  foreach(candidate IN ITEMS ${SADDLE_PATH_PYTHON3} /usr/bin/python3)
    if(EXISTS "${candidate}")
      # The interpreter's own path, not a shim's that may resolve to another one elsewhere.
      execute_process(COMMAND "${candidate}" -c "import numpy, sys; print(sys.executable)"
                      RESULT_VARIABLE numpy_missing OUTPUT_VARIABLE resolved
                      OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
      if(numpy_missing EQUAL 0 AND EXISTS "${resolved}")
        set(Python3_EXECUTABLE "${resolved}")
        break()
      endif()
    endif()
  endforeach()
endif()
find_package(Python3 COMPONENTS Interpreter Development.Module NumPy)
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 CONFIG)
if(NOT Python3_FOUND OR NOT pybind11_FOUND)
  message(FATAL_ERROR
    "The Python package needs python3-dev, python3-numpy and pybind11-dev "
    "(scripts/install-deps.sh installs them); configure with -DSADDLE_BUILD_PYTHON=OFF to build "
    "without it.")
endif()

# Under -DSADDLE_SANITIZE the extension needs the sanitizer runtimes loaded before the
# interpreter (which is not instrumented): the tests preload them. Without them the module is
# not built, and configure says so.
set(sanitizer_preload)
if(SADDLE_SANITIZE)
  string(REPLACE "," ";" sanitizers "${SADDLE_SANITIZE}")
  foreach(sanitizer IN LISTS sanitizers)
    if(sanitizer STREQUAL "address")
      set(runtime libasan.so)
    elseif(sanitizer STREQUAL "undefined")
      set(runtime libubsan.so)
    else()
      set(runtime "")
    endif()
    set(found "")
    if(runtime)
      execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=${runtime}
                      OUTPUT_VARIABLE found OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
    endif()
    if(NOT IS_ABSOLUTE "${found}" OR NOT EXISTS "${found}")
      message(WARNING "SADDLE_SANITIZE=${SADDLE_SANITIZE}: no runtime to preload for '${sanitizer}' "
                      "into Python; the Python package and its tests are not built in this build.")
      return()
    endif()
    list(APPEND sanitizer_preload "${found}")
  endforeach()
  list(JOIN sanitizer_preload ":" sanitizer_preload)
  message(STATUS "Python tests preload ${sanitizer_preload} (the interpreter is not instrumented)")
endif()

set(SADDLE_PYTHON_DIR ${CMAKE_CURRENT_BINARY_DIR} PARENT_SCOPE)
set(package_dir ${CMAKE_CURRENT_BINARY_DIR}/saddle)

# NO_EXTRAS: no link-time optimisation or stripping (the library is already optimised; LTO
# would only lengthen every link).
pybind11_add_module(saddle_python MODULE NO_EXTRAS src/module.cpp)
set_target_properties(saddle_python PROPERTIES
  OUTPUT_NAME _saddle
  LIBRARY_OUTPUT_DIRECTORY ${package_dir}
  CXX_VISIBILITY_PRESET hidden
  VISIBILITY_INLINES_HIDDEN ON)
saddle_warnings(saddle_python)
target_link_libraries(saddle_python PRIVATE saddle::saddle)

set(python_files __init__.py __init__.pyi py.typed)
set(copied)
foreach(f IN LISTS python_files)
  add_custom_command(OUTPUT ${package_dir}/${f}
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/saddle/${f} ${package_dir}/${f}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/saddle/${f})
  list(APPEND copied ${package_dir}/${f})
endforeach()
# The reader modules (TIFF, HDF5, DICOM) ship beside the extension, where the library looks
# first (src/io/reader_modules.cpp); setup.py copies them into the wheel with it.
foreach(module IN LISTS SADDLE_READER_MODULES)
  add_custom_command(OUTPUT ${package_dir}/${module}.so
    COMMAND ${CMAKE_COMMAND} -E copy_if_different $<TARGET_FILE:${module}> ${package_dir}/${module}.so
    DEPENDS ${module})
  list(APPEND copied ${package_dir}/${module}.so)
endforeach()
add_custom_target(saddle_python_files ALL DEPENDS ${copied})
add_dependencies(saddle_python saddle_python_files)

# The pytest suite, one ctest entry per file (so that ctest -j runs them side by side).
if(SADDLE_BUILD_TESTS)
  execute_process(COMMAND "${Python3_EXECUTABLE}" -c "import pytest"
                  RESULT_VARIABLE pytest_missing OUTPUT_QUIET ERROR_QUIET)
  if(NOT pytest_missing EQUAL 0)
    message(FATAL_ERROR "The Python tests need pytest for ${Python3_EXECUTABLE} (python3-pytest; "
                        "scripts/install-deps.sh installs it), or -DSADDLE_BUILD_PYTHON=OFF.")
  endif()
  set(python_tests
    test_api test_cli_equal test_skimage test_nocopy test_inputs test_errors test_resources test_threads
    test_interrupt test_solids test_concurrent_arenas test_read_interrupt test_levels test_empty_mesh test_normal_frames
    test_reader_modules test_working_memory)
  set(test_environment
    "PYTHONPATH=${CMAKE_CURRENT_BINARY_DIR}" "SADDLE_CLI=$<TARGET_FILE:saddle_cli>"
    "SADDLE_BUILD_DIR=${PROJECT_BINARY_DIR}" "PYTHONDONTWRITEBYTECODE=1")
  if(sanitizer_preload)
    # Leaks are the C++ suites' business: the interpreter keeps objects alive at exit on
    # purpose. RSS figures mean nothing under AddressSanitizer's quarantine; the tests that
    # measure them know the build is sanitized.
    list(APPEND test_environment "LD_PRELOAD=${sanitizer_preload}" "ASAN_OPTIONS=detect_leaks=0"
                                 "SADDLE_SANITIZED=1")
    message(STATUS "python.test_pip_install is left out of sanitized builds (packaging, not memory "
                   "safety; the installed extension could not load without the preload)")
  else()
    list(APPEND python_tests test_pip_install)
  endif()
  foreach(t IN LISTS python_tests)
    add_test(NAME python.${t}
             COMMAND "${Python3_EXECUTABLE}" -m pytest -q -p no:cacheprovider
                     ${CMAKE_CURRENT_SOURCE_DIR}/tests/${t}.py
             WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/tests)
    set_tests_properties(python.${t} PROPERTIES
      TIMEOUT 300
      ENVIRONMENT "${test_environment}")
  endforeach()
endif()
