add_library(gonio_server
  sqlite_db.cpp
  job_store.cpp
  job_finish.cpp
  job_rounds.cpp
  job_attempts.cpp
  job_detail.cpp
  job_listing.cpp
  auth.cpp
  metrics.cpp
  metrics_http.cpp
  http_guard.cpp
  rpc_metrics.cpp
  coordinator.cpp)
add_library(gonio::server ALIAS gonio_server)
target_include_directories(gonio_server PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                        PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(gonio_server
  PUBLIC gonio::storage gonio::proto gRPC::grpc++
  PRIVATE gRPC::grpc++_reflection SQLite::SQLite3 spdlog::spdlog OpenSSL::Crypto
          PkgConfig::httplib gonio::warnings)

add_subdirectory(dashboard)

add_executable(gonio-coordinator main.cpp)
target_link_libraries(gonio-coordinator PRIVATE gonio::server gonio::dashboard CLI11::CLI11 spdlog::spdlog
                      absl::synchronization gonio::warnings)
