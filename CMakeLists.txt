cmake_minimum_required(VERSION 3.25)
project(gonio VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
# The static libraries are also linked into the Python module (client/python), a shared object.
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

find_package(Threads REQUIRED)
find_package(Protobuf REQUIRED)
find_package(gRPC CONFIG REQUIRED)
find_package(absl CONFIG REQUIRED)
find_package(embree 3 CONFIG REQUIRED)
find_package(TBB CONFIG REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(spdlog CONFIG REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(OpenSSL REQUIRED)
find_package(PNG REQUIRED)
# cpp-httplib (Debian's libcpp-httplib-dev ships a shared library and only a pkg-config file):
# the coordinator's /metrics (issue 13) and web dashboard (issue 15), and their tests.
find_package(PkgConfig REQUIRED)
pkg_check_modules(httplib REQUIRED IMPORTED_TARGET GLOBAL cpp-httplib)

# Warnings as an interface target, linked by every gonio target.
add_library(gonio_warnings INTERFACE)
target_compile_options(gonio_warnings INTERFACE -Wall -Wextra -Wno-unused-parameter)
add_library(gonio::warnings ALIAS gonio_warnings)

add_compile_definitions(GONIO_VERSION="${PROJECT_VERSION}")

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
include(CTest)
add_subdirectory(proto)
add_subdirectory(storage)
add_subdirectory(worker)
add_subdirectory(server)
add_subdirectory(client)
if(BUILD_TESTING)
  add_subdirectory(tests)
endif()
