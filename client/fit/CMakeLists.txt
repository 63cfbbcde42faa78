# `gonio fit`'s model and solver (issue 11): a rough dielectric microfacet lobe (Walter et al.
# 2007, Beckmann or GGX) plus a Lambertian term per bin, fitted to a BRDF database by weighted
# least squares with Ceres (Debian's libceres-dev). Tested without the CLI (tests/fit).
find_package(Ceres REQUIRED)
add_library(gonio_fit microfacet.cpp fit_data.cpp fit.cpp)
add_library(gonio::fit ALIAS gonio_fit)
target_include_directories(gonio_fit PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(gonio_fit
  PUBLIC gonio::storage gonio::proto absl::status absl::statusor
  PRIVATE Ceres::ceres absl::strings absl::str_format gonio::warnings)
