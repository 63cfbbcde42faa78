add_library(gonio_client
  presets.cpp
  embedded.cpp
  commands.cpp)
add_library(gonio::client ALIAS gonio_client)
target_include_directories(gonio_client PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                        PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(gonio_client
  PUBLIC gonio::storage gonio::proto gRPC::grpc++
  PRIVATE gonio::server gonio::worker CLI11::CLI11 spdlog::spdlog gonio::warnings)

add_executable(gonio main.cpp)
target_link_libraries(gonio PRIVATE gonio::client CLI11::CLI11 gonio::warnings)
