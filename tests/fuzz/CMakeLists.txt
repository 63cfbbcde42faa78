# Fuzzing (issue 13): four libFuzzer targets over what the coordinator and the CLI take from
# outside -- the material text parser and validator, the sampling plan, a worker's capture tree
# (storage::CheckCaptureTree) and a BRDF database file -- with a committed seed corpus in corpus/.
#
# This file has two modes.
#  - As part of the gonio build (g++): each target is linked with replay_main.cpp and replays
#    the committed corpus once (tests FuzzReplay.*, label unit), and the tests Fuzz.* (label fuzz)
#    run deploy/fuzz.sh, which builds the real libFuzzer targets with clang in BUILD/fuzz and
#    runs each for GONIO_FUZZ_SECONDS.
#  - As a project of its own (what deploy/fuzz.sh configures, with clang++-14): only gonio's
#    proto and storage libraries and the four targets, all compiled with coverage and
#    -fsanitize=address,undefined, the targets linked with -fsanitize=fuzzer.

set(GONIO_FUZZ_TARGETS material plan capture_tree database)

if(CMAKE_CURRENT_SOURCE_DIR STREQUAL CMAKE_SOURCE_DIR)
  cmake_minimum_required(VERSION 3.25)
  project(gonio_fuzz LANGUAGES CXX)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "the fuzz targets need clang (deploy/fuzz.sh uses clang++-14), "
                        "not ${CMAKE_CXX_COMPILER_ID}")
  endif()
  set(CMAKE_CXX_STANDARD 20)
  set(CMAKE_CXX_STANDARD_REQUIRED ON)
  set(CMAKE_CXX_EXTENSIONS OFF)
  set(CMAKE_POSITION_INDEPENDENT_CODE ON)
  get_filename_component(GONIO_ROOT ${CMAKE_CURRENT_SOURCE_DIR}/../.. ABSOLUTE)
  file(READ ${GONIO_ROOT}/CMakeLists.txt root_lists)
  string(REGEX MATCH "project\\(gonio VERSION ([0-9.]+)" _ "${root_lists}")
  add_compile_definitions(GONIO_VERSION="${CMAKE_MATCH_1}")

  find_package(Threads REQUIRED)
  find_package(Protobuf REQUIRED)
  find_package(gRPC CONFIG REQUIRED)
  find_package(absl CONFIG REQUIRED)
  find_package(SQLite3 REQUIRED)
  find_package(OpenSSL REQUIRED)
  add_library(gonio_warnings INTERFACE)
  target_compile_options(gonio_warnings INTERFACE -Wall -Wno-unused-parameter)
  add_library(gonio::warnings ALIAS gonio_warnings)

  # Coverage for libFuzzer and the sanitizers on everything compiled here; a UBSan finding
  # aborts (libFuzzer then keeps the input) instead of printing and going on.
  string(APPEND CMAKE_CXX_FLAGS " -fsanitize=fuzzer-no-link,address,undefined"
                                " -fno-sanitize-recover=all -fno-omit-frame-pointer")
  set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
  add_subdirectory(${GONIO_ROOT}/proto proto)
  add_subdirectory(${GONIO_ROOT}/storage storage)
  foreach(t ${GONIO_FUZZ_TARGETS})
    add_executable(${t}_fuzz ${t}_fuzz.cpp)
    target_link_libraries(${t}_fuzz PRIVATE gonio::storage gonio::proto)
    target_link_options(${t}_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
  endforeach()
  return()
endif()

# --- part of the gonio build ---
set(GONIO_FUZZ_SECONDS 30 CACHE STRING "seconds each libFuzzer target runs in the Fuzz.* tests")
set(corpus ${CMAKE_CURRENT_SOURCE_DIR}/corpus)

foreach(t ${GONIO_FUZZ_TARGETS})
  add_executable(${t}_fuzz_replay ${t}_fuzz.cpp replay_main.cpp)
  target_link_libraries(${t}_fuzz_replay PRIVATE gonio::storage gonio::proto gonio::warnings)
  set(seeds ${corpus}/${t})
  if(t STREQUAL "material")
    list(APPEND seeds ${CMAKE_SOURCE_DIR}/client/presets)
  endif()
  add_test(NAME FuzzReplay.${t} COMMAND ${t}_fuzz_replay ${seeds})
  set_tests_properties(FuzzReplay.${t} PROPERTIES LABELS unit TIMEOUT 300)
endforeach()

# The binary seeds (corpus/capture_tree, corpus/database) come from real traces; regenerate them
# when the formats change (tests/fuzz/seed_maker.cpp says how).
add_executable(fuzz_seed_maker seed_maker.cpp)
target_link_libraries(fuzz_seed_maker PRIVATE gonio::worker gonio::storage gonio::proto
                      gonio::warnings)

# The clang build is one test that the runs need (a fixture), so `ctest -j` builds it once.
set(fuzz_dir ${CMAKE_BINARY_DIR}/fuzz)
add_test(NAME Fuzz.Build
         COMMAND ${CMAKE_SOURCE_DIR}/deploy/fuzz.sh --build-dir ${fuzz_dir} --build-only)
set_tests_properties(Fuzz.Build PROPERTIES LABELS fuzz TIMEOUT 1800
                     FIXTURES_SETUP gonio_fuzz_build)
foreach(t ${GONIO_FUZZ_TARGETS})
  add_test(NAME Fuzz.${t}
           COMMAND ${CMAKE_SOURCE_DIR}/deploy/fuzz.sh --build-dir ${fuzz_dir} --no-build
                   --seconds ${GONIO_FUZZ_SECONDS} ${t})
  set_tests_properties(Fuzz.${t} PROPERTIES LABELS fuzz TIMEOUT 900
                       FIXTURES_REQUIRED gonio_fuzz_build)
endforeach()
