# `gonio measure`'s virtual instruments (issue 29): gloss meters (ISO 2813 / ASTM D523), multi-angle
# colour (ASTM E2194) and the flop index, read off a BRDF database through storage's query.
# Fresnel comes from worker/optics, the one implementation the tracer uses. Tested without the CLI
# (tests/instruments).
add_library(gonio_instruments gloss.cpp measure.cpp)
add_library(gonio::instruments ALIAS gonio_instruments)
target_include_directories(gonio_instruments PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(gonio_instruments
  PUBLIC gonio::storage gonio::proto gonio::colour absl::status absl::statusor
  PRIVATE gonio::worker absl::strings absl::str_format gonio::warnings)
