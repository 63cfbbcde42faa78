# `gonio export`'s writers (gonio::export): RGL .bsdf, MERL binary, Klems XML (pugixml, from
# Debian's libpugixml-dev) and CSV, all evaluated through storage::BrdfQuery; tested without the
# CLI in tests/export.
find_package(pugixml REQUIRED)
add_library(gonio_export export.cpp export_util.cpp marginal2d.cpp rgl.cpp merl.cpp klems.cpp
                         csv.cpp pbsdf.cpp)
add_library(gonio::export ALIAS gonio_export)
target_include_directories(gonio_export PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(gonio_export
  PUBLIC gonio::storage gonio::colour gonio::proto absl::status absl::statusor
  PRIVATE pugixml::pugixml TBB::tbb absl::strings absl::str_format gonio::warnings)
