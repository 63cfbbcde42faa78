# Benchmarks: programs that print figures, run by hand (never by ctest). Build with
#   cmake --build BUILD --target storage_size_accuracy_bench && BUILD/bin/storage_size_accuracy_bench
add_executable(storage_size_accuracy_bench size_accuracy_bench.cpp)
target_link_libraries(storage_size_accuracy_bench PRIVATE gonio::storage gonio::worker
                      gonio::warnings)

# Tracer against raw Embree on the Figure 6 paint (issue 4): segments per second per core, ratio.
#   cmake --build BUILD --target worker_throughput_bench && BUILD/bin/worker_throughput_bench
add_executable(worker_throughput_bench worker_throughput_bench.cpp)
target_link_libraries(worker_throughput_bench PRIVATE gonio::worker gonio::proto gonio::warnings)

# Flat stacks (issue 9 item 5): one tree reused for every ray against tracing each; grazing cost.
#   cmake --build BUILD --target flat_stack_bench && BUILD/bin/flat_stack_bench
add_executable(flat_stack_bench flat_stack_bench.cpp)
target_link_libraries(flat_stack_bench PRIVATE gonio::worker gonio::proto gonio::warnings)
