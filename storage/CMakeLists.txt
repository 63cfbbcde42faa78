add_library(gonio_storage
  sphere.cpp
  transform.cpp
  capture_tree.cpp
  interpolation.cpp
  brdf.cpp
  plausibility.cpp
  incident_brdf.cpp
  query.cpp
  query_index.cpp
  capture_error.cpp
  interpolation_error.cpp
  rounds.cpp
  database.cpp)
add_library(gonio::storage ALIAS gonio_storage)
target_include_directories(gonio_storage PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(gonio_storage
  PUBLIC gonio::proto absl::status absl::statusor
  PRIVATE SQLite::SQLite3 OpenSSL::Crypto gonio::warnings)
