# The small JSON writer behind the CLI's --json output and the dashboard's API (json_writer.h says
# why it is not protobuf's printer).
add_library(gonio_json json_writer.cpp)
add_library(gonio::json ALIAS gonio_json)
target_include_directories(gonio_json PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(gonio_json PRIVATE gonio::warnings)
