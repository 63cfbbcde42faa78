# Benchmarks: programs that print figures, run by hand (never by ctest). Build with
#   cmake --build BUILD --target storage_size_accuracy_bench && BUILD/bin/storage_size_accuracy_bench
add_executable(storage_size_accuracy_bench size_accuracy_bench.cpp)
target_link_libraries(storage_size_accuracy_bench PRIVATE gonio::storage gonio::worker
                      gonio::warnings)

# Tracer against raw Embree on the Figure 6 paint (issue 4): segments per second per core, ratio.
#   cmake --build BUILD --target worker_throughput_bench && BUILD/bin/worker_throughput_bench
add_executable(worker_throughput_bench worker_throughput_bench.cpp)
target_link_libraries(worker_throughput_bench PRIVATE gonio::worker gonio::proto gonio::warnings)

# BrdfQuery (issue 7): Evaluate, Sample and Pdf per second per core on a 20-bin paint database
# with 18 incident angles, beside an analytic Walter-Beckmann evaluation.
#   cmake --build BUILD --target storage_query_bench && BUILD/bin/storage_query_bench
add_executable(storage_query_bench query_bench.cpp)
target_link_libraries(storage_query_bench PRIVATE gonio::storage gonio::worker gonio::warnings)
target_compile_definitions(storage_query_bench PRIVATE
  GONIO_SOURCE_DIR="${PROJECT_SOURCE_DIR}" GONIO_BENCH_DIR="${CMAKE_BINARY_DIR}")
