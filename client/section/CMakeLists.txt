# `gonio section` (issue 30): a to-scale cross-section of a material's tile, drawn with cairo
# (Debian's libcairo2-dev via pkg-config) from the worker's own placement (gonio::worker's
# gonio/worker/microstructure.h); tested without the CLI (tests/section).
find_package(PkgConfig REQUIRED)
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)

add_library(gonio_section section.cpp)
add_library(gonio::section ALIAS gonio_section)
target_include_directories(gonio_section PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(gonio_section
  PUBLIC gonio::proto absl::status absl::statusor
  PRIVATE gonio::worker gonio::colour PkgConfig::CAIRO absl::strings absl::str_format
          gonio::warnings)
