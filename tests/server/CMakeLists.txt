# tests for server/
gonio_test(job_store_test LABEL unit
  SOURCES job_store_test.cpp
  LIBS gonio::server gonio::storage)
# The job store is a private part of gonio_server; its unit test reaches into the folder.
target_include_directories(job_store_test PRIVATE ${CMAKE_SOURCE_DIR}/server)

# grpc.health.v1 for the tests' health checks (Debian's gRPC ships no .proto for it).
set(HEALTH_PROTO ${CMAKE_CURRENT_SOURCE_DIR}/proto/grpc/health/v1/health.proto)
set(HEALTH_GEN ${CMAKE_CURRENT_BINARY_DIR}/gen)
file(MAKE_DIRECTORY ${HEALTH_GEN})
set(HEALTH_SRCS ${HEALTH_GEN}/grpc/health/v1/health.pb.cc
                ${HEALTH_GEN}/grpc/health/v1/health.grpc.pb.cc)
add_custom_command(
  OUTPUT ${HEALTH_SRCS}
  COMMAND protobuf::protoc
    --proto_path=${CMAKE_CURRENT_SOURCE_DIR}/proto
    --cpp_out=${HEALTH_GEN}
    --grpc_out=${HEALTH_GEN}
    --plugin=protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>
    ${HEALTH_PROTO}
  DEPENDS ${HEALTH_PROTO}
  COMMENT "protoc: grpc.health.v1 (tests)")
add_library(gonio_test_health STATIC ${HEALTH_SRCS})
target_include_directories(gonio_test_health PUBLIC ${HEALTH_GEN})
target_link_libraries(gonio_test_health PUBLIC protobuf::libprotobuf gRPC::grpc++)

gonio_test(coordinator_test LABEL integration
  SOURCES coordinator_test.cpp
  LIBS gonio::server gonio::worker gonio::storage gonio_test_health)

gonio_test(server_cli_test LABEL integration
  SOURCES cli_test.cpp
  LIBS gonio::storage gonio_test_health gonio_test_common)
add_dependencies(server_cli_test gonio-coordinator gonio-worker)

gonio_test(worker_fault_test LABEL fault
  SOURCES worker_fault_test.cpp
  LIBS gonio::server gonio::worker gonio::storage)

# The renderer's service (BrdfService Evaluate/Sample/Pdf) and its per-job query cache.
gonio_test(query_cache_test LABEL unit
  SOURCES query_cache_test.cpp
  LIBS absl::status absl::statusor)
target_include_directories(query_cache_test PRIVATE ${CMAKE_SOURCE_DIR}/server)
gonio_test(brdf_service_test LABEL integration
  SOURCES brdf_service_test.cpp
  LIBS gonio::server gonio::storage)

# Issue 13: the coordinator's bugs B1-B9, completion checks, integrity and limits.
gonio_test(harden_test LABEL fault
  SOURCES harden_test.cpp
  LIBS gonio::server gonio::worker gonio::storage SQLite::SQLite3)
target_include_directories(harden_test PRIVATE ${CMAKE_SOURCE_DIR}/server)
gonio_test(harden_process_test LABEL fault
  SOURCES harden_process_test.cpp
  LIBS gonio::storage gonio_test_common SQLite::SQLite3)
add_dependencies(harden_process_test gonio-coordinator gonio-worker gonio)
# TLS, bearer tokens and roles (issue 13): real coordinator, worker and CLI processes.
gonio_test(auth_test LABEL integration
  SOURCES auth_test.cpp
  LIBS gonio::proto gonio_test_health gonio_test_common)
add_dependencies(auth_test gonio gonio-coordinator gonio-worker)
gonio_test(auth_unit_test LABEL unit
  SOURCES auth_unit_test.cpp
  LIBS gonio::server gonio::proto)
target_include_directories(auth_unit_test PRIVATE ${CMAKE_SOURCE_DIR}/server)
# Issue 13's operations items in the store: attempt log, priorities, metrics and their format.
gonio_test(job_ops_test LABEL unit
  SOURCES job_ops_test.cpp
  LIBS gonio::server gonio::storage)
target_include_directories(job_ops_test PRIVATE ${CMAKE_SOURCE_DIR}/server)
# The same on real processes: /metrics through a job with a real worker, priorities, `gonio logs`
# and `gonio priority`, and their role checks.
gonio_test(ops_process_test LABEL integration
  SOURCES ops_process_test.cpp
  LIBS gonio::proto gonio_test_common PkgConfig::httplib)
add_dependencies(ops_process_test gonio gonio-coordinator gonio-worker)
# Issue 13: one job through three coordinator SIGKILLs, two SIGTERMs and a worker SIGKILL during
# each; byte-identical to the embedded run, attempts no more than the kills explain.
gonio_test(repeated_fault_test LABEL fault
  SOURCES repeated_fault_test.cpp
  LIBS gonio::proto gonio_test_common SQLite::SQLite3)
add_dependencies(repeated_fault_test gonio-coordinator gonio-worker gonio)
# Issue 27: who sees whose jobs (gRPC, CLI, dashboard), on real processes.
gonio_test(isolation_test LABEL integration
  SOURCES isolation_test.cpp
  LIBS gonio::proto gonio_test_common PkgConfig::httplib gRPC::grpc++)
add_dependencies(isolation_test gonio gonio-coordinator gonio-worker)
# Issue 27: the probe's attacks on a shared coordinator, each refused while it serves others.
gonio_test(abuse_test LABEL fault
  SOURCES abuse_test.cpp
  LIBS gonio::proto gonio::storage gonio_test_common PkgConfig::httplib gRPC::grpc++
       SQLite::SQLite3)
add_dependencies(abuse_test gonio gonio-coordinator gonio-worker)
# Issue 27 item 4: no task trees stay in jobs.sqlite after a job; a 100,000-task job finishes.
# The latter takes about 23 min on two shared cores, so it is a program run by hand, outside
# ctest (the suite stays well under 30 min):
#   cmake --build BUILD --target scale_100k_test && BUILD/bin/scale_100k_test
gonio_test(scale_test LABEL integration
  SOURCES scale_test.cpp
  LIBS gonio_test_common absl::strings SQLite::SQLite3)
add_dependencies(scale_test gonio gonio-coordinator gonio-worker)
add_executable(scale_100k_test scale_test.cpp)
target_link_libraries(scale_100k_test PRIVATE gonio_test_common absl::strings SQLite::SQLite3
                      GTest::gtest GTest::gmock GTest::gtest_main gonio::warnings)
target_include_directories(scale_100k_test PRIVATE ${CMAKE_SOURCE_DIR}/tests/common)
target_compile_definitions(scale_100k_test PRIVATE GONIO_SCALE_100K
  GONIO_BIN_DIR="${CMAKE_BINARY_DIR}/bin" GONIO_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
add_dependencies(scale_100k_test gonio gonio-coordinator gonio-worker)
# Issue 27 item 4: workers lease again within 2 s of a coordinator's return after a 5 s outage.
gonio_test(outage_test LABEL fault
  SOURCES outage_test.cpp
  LIBS gonio_test_common)
add_dependencies(outage_test gonio gonio-coordinator gonio-worker)
# Issue 31 item 2: a target-error job's rounds as tasks, on real processes (127.0.0.1).
gonio_test(rounds_test LABEL integration
  SOURCES rounds_test.cpp
  LIBS gonio_test_common)
add_dependencies(rounds_test gonio-coordinator gonio-worker gonio)
# Issue 31 item 2: a target-error job's rounds resume across a restart of the job store.
gonio_test(rounds_store_test LABEL fault
  SOURCES rounds_store_test.cpp
  LIBS gonio::server gonio::worker gonio::storage gonio_test_common)
target_include_directories(rounds_store_test PRIVATE ${CMAKE_SOURCE_DIR}/server)
