add_library(gonio_worker
  optics.cpp
  height_field.cpp
  inclusions.cpp
  microstructure.cpp
  platelet_optics.cpp
  stack_optics.cpp
  coherence.cpp
  geometry.cpp
  ray_tree.cpp
  ray_tree_polar.cpp
  tracer.cpp
  throughput.cpp
  worker_loop.cpp)
add_library(gonio::worker ALIAS gonio_worker)
target_include_directories(gonio_worker PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                        PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(gonio_worker
  PUBLIC gonio::storage gonio::proto gRPC::grpc++
  PRIVATE embree TBB::tbb spdlog::spdlog gonio::warnings)

add_executable(gonio-worker main.cpp)
target_link_libraries(gonio-worker PRIVATE gonio::worker CLI11::CLI11 spdlog::spdlog gonio::warnings)
# The tracer's inner loop at -O3 whatever the build type (RelWithDebInfo's -O2 inlines less):
# ~3% of worker_throughput_bench. The same instruction set as -O2 and no reassociation, so the
# results are the same bit for bit.
set_source_files_properties(geometry.cpp ray_tree.cpp optics.cpp inclusions.cpp height_field.cpp
                            PROPERTIES COMPILE_OPTIONS "-O3")
# The stacks' closed form (issue 25) is complex arithmetic on finite values only: Fortran's rules
# (no NaN recovery in products, __muldc3) keep its node loop inline.
set_source_files_properties(stack_optics.cpp PROPERTIES COMPILE_OPTIONS "-O3;-fcx-fortran-rules")
