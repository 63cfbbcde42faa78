# `gonio plot`'s numbers and drawing (cairo, from Debian's libcairo2-dev via pkg-config): a BRDF
# database at one incident direction as a PNG or SVG, tested without the CLI (tests/plot); and a
# sweep's readings (`gonio plot --sweep`, sweep_plot.h; nlohmann-json reads sweep.json).
find_package(PkgConfig REQUIRED)
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)

find_package(nlohmann_json 3 CONFIG REQUIRED)

add_library(gonio_plot plot_data.cpp plot_draw.cpp sweep_plot.cpp)
add_library(gonio::plot ALIAS gonio_plot)
target_include_directories(gonio_plot PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(gonio_plot
  PUBLIC gonio::storage gonio::colour gonio::proto absl::status absl::statusor
  PRIVATE PkgConfig::CAIRO nlohmann_json::nlohmann_json absl::strings absl::str_format gonio::warnings)
