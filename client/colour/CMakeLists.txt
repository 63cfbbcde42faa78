add_library(gonio_colour colour.cpp)
add_library(gonio::colour ALIAS gonio_colour)
target_include_directories(gonio_colour PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(gonio_colour PUBLIC gonio::proto absl::status absl::statusor
                                   PRIVATE gonio::warnings)
