find_package(GTest CONFIG REQUIRED)
find_package(benchmark CONFIG REQUIRED)
include(GoogleTest)

# gonio_test(NAME LABEL label SOURCES ... LIBS ...): one GoogleTest binary, its tests discovered
# into CTest with the label (unit, physics, integration, fault).
function(gonio_test name)
  cmake_parse_arguments(T "" "LABEL;TIMEOUT" "SOURCES;LIBS;PROPERTIES" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gmock GTest::gtest_main gonio::warnings)
  target_compile_definitions(${name} PRIVATE
    GONIO_BIN_DIR="${CMAKE_BINARY_DIR}/bin" GONIO_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 600)
  endif()
  gtest_discover_tests(${name} PROPERTIES LABELS ${T_LABEL} TIMEOUT ${T_TIMEOUT} ${T_PROPERTIES}
                       DISCOVERY_TIMEOUT 60)
endfunction()

add_subdirectory(common)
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
add_subdirectory(format)
add_subdirectory(dashboard)
add_subdirectory(fuzz)
