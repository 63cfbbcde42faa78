# The presets in presets/*.textproto are compiled into the client as string literals.
file(GLOB GONIO_PRESET_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/presets/*.textproto)
set(GONIO_PRESETS_CPP ${CMAKE_CURRENT_BINARY_DIR}/embedded_presets.cpp)
add_custom_command(
  OUTPUT ${GONIO_PRESETS_CPP}
  COMMAND ${CMAKE_COMMAND} -DPRESET_DIR=${CMAKE_CURRENT_SOURCE_DIR}/presets
          -DOUT=${GONIO_PRESETS_CPP} -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/embed_presets.cmake
  DEPENDS ${GONIO_PRESET_FILES} ${CMAKE_CURRENT_SOURCE_DIR}/cmake/embed_presets.cmake
  COMMENT "Embedding client presets")

# JSON for --json output and the dashboard (gonio::json).
add_subdirectory(json)
# Colorimetry (CIE 1931, D65, CIELAB, sRGB), shared by the CLI, plots and the renderer.
add_subdirectory(colour)
# `gonio plot`: cairo drawing of a database (gonio::plot).
add_subdirectory(plot)
# The spectral renderer behind `gonio render` and `gonio gallery`.
add_subdirectory(render)
# `gonio export`: RGL, MERL, Klems XML and CSV writers (gonio::export).
add_subdirectory(export)
# `gonio fit`: analytic BRDF fits with Ceres (gonio::fit).
add_subdirectory(fit)
# `gonio measure`: virtual gloss meters and multi-angle spectrophotometers (gonio::instruments).
add_subdirectory(instruments)
# `gonio sweep`: field paths and parameter grids over a material (gonio::sweep).
add_subdirectory(sweep)
# `gonio design`: inverse design with NLopt (gonio::design).
add_subdirectory(design)
# `gonio section`: a to-scale cross-section of a material's tile (gonio::section).
add_subdirectory(section)

find_package(PkgConfig REQUIRED)
pkg_check_modules(cairo REQUIRED IMPORTED_TARGET cairo)
add_library(gonio_client
  presets.cpp
  ${GONIO_PRESETS_CPP}
  embedded.cpp
  remote.cpp
  theta_auto.cpp
  # The CLI (DESIGN.md: client/cli/ holds main, the command table, one file per command,
  # progress and flags).
  cli/progress.cpp
  cli/sampling_flags.cpp
  cli/plot_command.cpp
  cli/render_command.cpp
  cli/gallery_command.cpp
  cli/export_command.cpp
  cli/fit_command.cpp
  cli/measure_command.cpp
  cli/sweep_command.cpp
  cli/farm_jobs.cpp
  cli/design_command.cpp
  cli/section_command.cpp
  cli/remote_command.cpp
  cli/logs_command.cpp
  cli/priority_command.cpp
  cli/index_command.cpp
  cli/delete_command.cpp
  cli/terminal_text.cpp
  cli/json_output.cpp
  cli/commands.cpp)
add_library(gonio::client ALIAS gonio_client)
target_include_directories(gonio_client PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                        PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}
                                                ${CMAKE_CURRENT_SOURCE_DIR}/cli)
target_link_libraries(gonio_client
  PUBLIC gonio::storage gonio::proto gonio::colour gonio::json gRPC::grpc++
  PRIVATE gonio::server gonio::worker gonio::plot gonio::render gonio::export gonio::fit gonio::instruments
          gonio::sweep gonio::design gonio::section
          PkgConfig::cairo CLI11::CLI11 spdlog::spdlog gonio::warnings)

add_executable(gonio cli/main.cpp)
target_link_libraries(gonio PRIVATE gonio::client gonio::warnings)
# `import gonio`: Python bindings (pybind11) over the client, storage and colour libraries.
add_subdirectory(python)
