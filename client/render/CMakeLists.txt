# The spectral renderer (issue 8): scenes on Embree, spectral path tracing through BRDF databases
# (paper 3.5), colour and image files. Tested without the CLI (tests/render).
find_package(OpenEXR CONFIG REQUIRED)
add_library(gonio_render
  bsdf.cpp
  image.cpp
  accel.cpp
  scene.cpp
  scenes.cpp
  teapot.cpp
  integrator.cpp)
add_library(gonio::render ALIAS gonio_render)
target_include_directories(gonio_render PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                        PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(gonio_render
  PUBLIC gonio::storage gonio::colour absl::status absl::statusor
  PRIVATE embree TBB::tbb PNG::PNG OpenEXR::OpenEXR gonio::warnings)
