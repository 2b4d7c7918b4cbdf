# Installs the build tree into a scratch prefix and builds a small program against it with
# find_package(saddle), exactly as a user would. The install step needs the built library and
# program, which ctest finds after a full build.
set(SADDLE_PACKAGE_PREFIX ${CMAKE_BINARY_DIR}/package-prefix)
add_test(NAME PackageConsumer
  COMMAND ${CMAKE_COMMAND}
    -DBIN=${CMAKE_BINARY_DIR}
    -DSRC=${CMAKE_CURRENT_SOURCE_DIR}/consumer
    -DPREFIX=${SADDLE_PACKAGE_PREFIX}
    -DWORK=${CMAKE_CURRENT_BINARY_DIR}/consumer-build
    -DCONFIG=$<CONFIG>
    -DLIBDIR=${CMAKE_INSTALL_LIBDIR}
    -DGENERATOR=${CMAKE_GENERATOR}
    -DCXX=${CMAKE_CXX_COMPILER}
    -DSANITIZE=${SADDLE_SANITIZE}
    -P ${CMAKE_CURRENT_SOURCE_DIR}/run_consumer.cmake)
set_tests_properties(PackageConsumer PROPERTIES TIMEOUT 600 LABELS package)
