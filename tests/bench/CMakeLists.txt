# Benchmarks: programs that print figures, run by hand (never by ctest, but for the short runs of
# load_bench and optical_constants_bench at the end of this file). Build with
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
# Time to accuracy (issue 9): full isotropic BRDFs of paint-rough-3 and pearl, today's tracer
# beside plan.scatter_splits / plan.surface_splits: wall time, rays, reference-free RMS error.
#   cmake --build BUILD --target time_to_accuracy_bench && BUILD/bin/time_to_accuracy_bench
add_executable(time_to_accuracy_bench time_to_accuracy_bench.cpp)
target_link_libraries(time_to_accuracy_bench PRIVATE gonio::storage gonio::worker gonio::proto
                      gonio::warnings)
target_compile_definitions(time_to_accuracy_bench PRIVATE GONIO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# The coordinator's cost per task at 1,000 and 10,000 tasks (issue 14): ms per task and the ratio.
#   cmake --build BUILD --target coordinator_cost_bench && BUILD/bin/coordinator_cost_bench
add_executable(coordinator_cost_bench coordinator_cost_bench.cpp)
target_link_libraries(coordinator_cost_bench PRIVATE gonio::client gonio::proto spdlog::spdlog
                      gonio::warnings)

# Coordinator scaling (issues 14, 27): 1 vs 2 worker processes, and simulated workers on a job
# (tasks/s, lease latency p50/p99, coordinator CPU and memory), on an empty store and on one with
# finished jobs in history; exits non-zero below issue 27's targets. Issue 27's figures:
#   cmake --build BUILD --target coordinator_scaling_bench gonio-coordinator gonio-worker
#   BUILD/bin/coordinator_scaling_bench --workers 1000 --tasks 20000 --skip-processes --repeat 3
# The suite runs a short version (no error, every task once, figures printed; the targets are
# the full run's, on an idle machine).
add_executable(coordinator_scaling_bench coordinator_scaling_bench.cpp)
target_link_libraries(coordinator_scaling_bench PRIVATE gonio::client gonio::worker gonio::proto
                      gRPC::grpc++ spdlog::spdlog SQLite::SQLite3 gonio::warnings)
target_compile_definitions(coordinator_scaling_bench PRIVATE GONIO_BIN_DIR="${CMAKE_BINARY_DIR}/bin")
add_dependencies(coordinator_scaling_bench gonio-coordinator)
add_test(NAME CoordinatorScalingBench.Short
         COMMAND coordinator_scaling_bench --workers 100 --tasks 2000 --history 5000
                 --skip-processes --no-targets)
set_tests_properties(CoordinatorScalingBench.Short PROPERTIES LABELS integration TIMEOUT 600)
# BrdfQuery (issue 7): Evaluate, Sample and Pdf per second per core on a 20-bin paint database
# with 18 incident angles, beside an analytic Walter-Beckmann evaluation.
#   cmake --build BUILD --target storage_query_bench && BUILD/bin/storage_query_bench
add_executable(storage_query_bench query_bench.cpp)
target_link_libraries(storage_query_bench PRIVATE gonio::storage gonio::worker gonio::warnings)
target_compile_definitions(storage_query_bench PRIVATE
  GONIO_SOURCE_DIR="${PROJECT_SOURCE_DIR}" GONIO_BENCH_DIR="${CMAKE_BINARY_DIR}")
# The renderer on the Figure 6 scene (issue 8): path samples per second per core beside the cost
# of as many rtcIntersect1 calls in the same run.
#   cmake --build BUILD --target render_bench && BUILD/bin/render_bench
add_executable(render_bench render_bench.cpp)
target_link_libraries(render_bench PRIVATE gonio::render gonio::worker gonio::storage
                      gonio::proto gonio::warnings)
target_compile_definitions(render_bench PRIVATE GONIO_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
# Python bindings (issue 12): db.eval through Python beside the C++ loop and the CLI, a script:
#   cmake --build BUILD --target gonio gonio_python
#   PYTHONPATH=BUILD/client/python GONIO_BIN_DIR=BUILD/bin /usr/bin/python3 tests/bench/python_eval_bench.py
# Load on the coordinator (issue 13): 100 `gonio status` processes (then 100 gRPC channels)
# polling and 50 Watch streams while 4 workers run a job; p50/p99 latency, the coordinator's
# threads and RSS; exits non-zero on any error. The suite runs it briefly (LoadBench.ZeroErrors).
#   cmake --build BUILD --target load_bench gonio gonio-coordinator gonio-worker
#   BUILD/bin/load_bench [--pollers 100] [--watchers 50] [--workers 4] [--seconds 20]
add_executable(load_bench load_bench.cpp)
target_link_libraries(load_bench PRIVATE gonio::proto gonio_test_common gRPC::grpc++
                      gonio::warnings)
add_dependencies(load_bench gonio gonio-coordinator gonio-worker)
add_test(NAME LoadBench.ZeroErrors COMMAND load_bench --seconds 8)
set_tests_properties(LoadBench.ZeroErrors PROPERTIES LABELS integration TIMEOUT 600)
# Real optical constants (issue 28): pearl-rutile's CPU per ray against pearl's (target <= 3x),
# metallic-silver beside them; exits 1 above the target. The suite runs it short
# (OpticalConstantsBench.PearlRutileWithinThreeTimesPearl).
#   cmake --build BUILD --target optical_constants_bench && BUILD/bin/optical_constants_bench
add_executable(optical_constants_bench optical_constants_bench.cpp)
target_link_libraries(optical_constants_bench PRIVATE gonio::client gonio::worker gonio::proto
                      gonio::warnings)
add_test(NAME OpticalConstantsBench.PearlRutileWithinThreeTimesPearl
         COMMAND optical_constants_bench --rays 1000 --repeats 3)
set_tests_properties(OpticalConstantsBench.PearlRutileWithinThreeTimesPearl PROPERTIES
                     LABELS physics TIMEOUT 300)

# Polarimetric records (issue 32): CPU and records' bytes against a plain run (<= 1.5x, <= 17x).
#   cmake --build BUILD --target polarimetric_cost_bench && BUILD/bin/polarimetric_cost_bench
add_executable(polarimetric_cost_bench polarimetric_cost_bench.cpp)
target_link_libraries(polarimetric_cost_bench PRIVATE gonio::client gonio::worker gonio::storage
                      gonio::proto SQLite::SQLite3 gonio::warnings)
# Per-bin efficiency of the ray tree (issue 31 item 1): variance x CPU per wavelength bin of the
# default tree against the split tree's, paint-rough-3, pearl and paint-particle-10 at theta 30;
# exits 1 above --max-ratio (1.5) in any bin.
#   cmake --build BUILD --target spectral_efficiency_bench && BUILD/bin/spectral_efficiency_bench
add_executable(spectral_efficiency_bench spectral_efficiency_bench.cpp)
target_link_libraries(spectral_efficiency_bench PRIVATE gonio::storage gonio::worker gonio::proto
                      gonio::warnings)
target_compile_definitions(spectral_efficiency_bench PRIVATE
                           GONIO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# The suite runs it short: paint-rough-3 only, 5000 rays, 4 seeds (~6 s; the records figure, the
# capture's own error, is as stable there as in the full run: sp0 1.60x in 570-770 nm).
add_test(NAME SpectralEfficiencyBench.DefaultWithinOneAndAHalfOfSplit
         COMMAND spectral_efficiency_bench --presets paint-rough-3 --rays 5000 --seeds 4)
set_tests_properties(SpectralEfficiencyBench.DefaultWithinOneAndAHalfOfSplit PROPERTIES
                     LABELS physics TIMEOUT 300)

# `gonio design --target --method surface` at full size (issue 29): paint-rough-3's roughness and
# sphere size from its own readings; recovered values, errors against the 10% allowed, runs, wall
# time and its ratio to one run; exits non-zero past 10%. By hand:
#   cmake --build BUILD --target design_readings_bench gonio && BUILD/bin/design_readings_bench
add_executable(design_readings_bench design_readings_bench.cpp)
target_link_libraries(design_readings_bench PRIVATE gonio::warnings)
target_compile_definitions(design_readings_bench PRIVATE GONIO_BIN_DIR="${CMAKE_BINARY_DIR}/bin")
add_dependencies(design_readings_bench gonio)
add_test(NAME DesignReadingsBench.Short
         COMMAND design_readings_bench --rays 500 --grid 3 --no-check)
set_tests_properties(DesignReadingsBench.Short PROPERTIES LABELS integration TIMEOUT 600)
# Full BRDF to a target (issue 31): `gonio run paint-rough-3 --theta 0,5,...,85 --target-error
# 0.05` on two cores against a 10^6-ray reference at theta 30 (traced once, kept in the build tree):
# wall time and relative RMS over 45 directions, with their ratios to 15 s and 0.06.
# --farm 1 also runs it on a coordinator with two workers (the same bytes or exit 1).
#   cmake --build BUILD --target target_error_bench && BUILD/bin/target_error_bench [--runs 3]
#     [--farm 1] [--time cpu]
add_executable(target_error_bench target_error_bench.cpp)
target_link_libraries(target_error_bench PRIVATE gonio::storage gonio::proto gonio_test_common
                      gonio::warnings)
target_compile_definitions(target_error_bench PRIVATE GONIO_BINARY_DIR="${PROJECT_BINARY_DIR}")
add_dependencies(target_error_bench gonio gonio-coordinator gonio-worker)
