# `gonio sweep`'s parameter grid (issue 29 item 2): FIELD paths into a material resolved by protobuf
# reflection, --set lists expanded into the variants of a grid, each validated before anything
# runs. Tested without the CLI (tests/sweep).
add_library(gonio_sweep field_path.cpp grid.cpp)
add_library(gonio::sweep ALIAS gonio_sweep)
target_include_directories(gonio_sweep PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(gonio_sweep
  PUBLIC gonio::proto absl::status absl::statusor
  PRIVATE absl::strings absl::str_format gonio::warnings)
