find_package(GTest CONFIG REQUIRED)
find_package(benchmark CONFIG REQUIRED)
include(GoogleTest)

# A whole number >= 1 that multiplies every test's CTest TIMEOUT; deploy/sanitize.sh sets it
# (and the environment variable of the same name, which tests/common/time_scale.h reads for the
# deadlines inside tests) because sanitized binaries run several times slower.
set(GONIO_TEST_TIME_SCALE 1 CACHE STRING "Multiplier of test timeouts (sanitizer builds)")

# gonio_test(NAME LABEL label SOURCES ... LIBS ...): one GoogleTest binary, its tests discovered
# into CTest with the label (unit, physics, integration, fault).
function(gonio_test name)
  cmake_parse_arguments(T "" "LABEL;TIMEOUT" "SOURCES;LIBS;PROPERTIES" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gmock GTest::gtest_main gonio::warnings)
  target_compile_definitions(${name} PRIVATE
    GONIO_BIN_DIR="${CMAKE_BINARY_DIR}/bin" GONIO_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  # time_scale.h for every test (GONIO_TEST_TIME_SCALE).
  target_include_directories(${name} PRIVATE ${CMAKE_SOURCE_DIR}/tests/common)
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 600)
  endif()
  math(EXPR T_TIMEOUT "${T_TIMEOUT} * ${GONIO_TEST_TIME_SCALE}")
  gtest_discover_tests(${name} PROPERTIES LABELS ${T_LABEL} TIMEOUT ${T_TIMEOUT} ${T_PROPERTIES}
                       DISCOVERY_TIMEOUT 60)
endfunction()

add_subdirectory(common)
add_subdirectory(proto)
add_subdirectory(storage)
add_subdirectory(worker)
add_subdirectory(server)
add_subdirectory(client)
add_subdirectory(paints)
add_subdirectory(bench)
add_subdirectory(deploy)
add_subdirectory(plot)
add_subdirectory(render)
add_subdirectory(export)
add_subdirectory(fit)
add_subdirectory(instruments)
add_subdirectory(sweep)
add_subdirectory(design)
add_subdirectory(section)
add_subdirectory(format)
add_subdirectory(dashboard)
add_subdirectory(fuzz)
