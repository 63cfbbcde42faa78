# Benchmarks: programs that print figures, run by hand (never by ctest). Build with
#   cmake --build BUILD --target storage_size_accuracy_bench && BUILD/bin/storage_size_accuracy_bench
add_executable(storage_size_accuracy_bench size_accuracy_bench.cpp)
target_link_libraries(storage_size_accuracy_bench PRIVATE gonio::storage gonio::worker
                      gonio::warnings)

# Tracer against raw Embree on the Figure 6 paint (issue 4): segments per second per core, ratio.
#   cmake --build BUILD --target worker_throughput_bench && BUILD/bin/worker_throughput_bench
add_executable(worker_throughput_bench worker_throughput_bench.cpp)
target_link_libraries(worker_throughput_bench PRIVATE gonio::worker gonio::proto gonio::warnings)

# The renderer on the Figure 6 scene (issue 8): path samples per second per core beside the cost
# of as many rtcIntersect1 calls in the same run.
#   cmake --build BUILD --target render_bench && BUILD/bin/render_bench
add_executable(render_bench render_bench.cpp)
target_link_libraries(render_bench PRIVATE gonio::render gonio::worker gonio::storage
                      gonio::proto gonio::warnings)
target_compile_definitions(render_bench PRIVATE GONIO_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
