# `gonio design`'s inverse design (issue 29 item 3): the --vary box, the distance between two BRDF
# databases, and a derivative-free minimisation with NLopt (Debian's libnlopt-cxx-dev): a global
# grid pass, then BOBYQA from its best point. Each evaluation is whatever the caller runs (the CLI:
# an embedded run with the target's plan and seed, so common random numbers keep the objective
# smooth). Tested without the CLI (tests/design).
find_package(NLopt CONFIG REQUIRED)
find_package(Eigen3 CONFIG REQUIRED)
add_library(gonio_design design.cpp)
add_library(gonio::design ALIAS gonio_design)
target_include_directories(gonio_design PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(gonio_design
  PUBLIC gonio::storage gonio::proto gonio::instruments gonio::colour absl::status absl::statusor
  PRIVATE NLopt::nlopt Eigen3::Eigen absl::strings absl::str_format gonio::warnings)
