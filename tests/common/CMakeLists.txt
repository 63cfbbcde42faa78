# Helpers shared by tests that start real processes and daemons (one library, issue 14): the
# processes themselves (process.h), gonio's binaries as a user drives them (cli_process.h) and
# the JSON they print (json.h).
add_library(gonio_test_common STATIC process.cpp cli_process.cpp json.cpp)
target_include_directories(gonio_test_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(gonio_test_common PRIVATE
  GONIO_BIN_DIR="${CMAKE_BINARY_DIR}/bin" GONIO_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
target_link_libraries(gonio_test_common PRIVATE gonio::warnings)

gonio_test(time_scale_test LABEL unit SOURCES time_scale_test.cpp LIBS gonio_test_common)
