# tests for the paints of issue 4: client/colour, the section 4 presets, and the physics they
# must show (roughness, particle size, pearl, energy, determinism). The physics tests trace the
# shipped presets with the real tracer (worker::TraceTask).
gonio_test(paints_colour_test LABEL unit SOURCES colour_test.cpp LIBS gonio::colour)
target_include_directories(paints_colour_test PRIVATE ${PROJECT_SOURCE_DIR}/client)

add_library(gonio_paints_test_util STATIC paint_util.cpp)
target_include_directories(gonio_paints_test_util PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(gonio_paints_test_util
  PUBLIC gonio::client gonio::worker gonio::storage gonio::proto PRIVATE gonio::warnings)

gonio_test(paints_presets_test LABEL unit SOURCES presets_test.cpp
           LIBS gonio_paints_test_util gonio::client)
target_include_directories(paints_presets_test PRIVATE ${PROJECT_SOURCE_DIR}/client)

# Physics, each with the real tracer; ray counts keep every test under ~60 s on 2 cores.
gonio_test(paints_roughness_test LABEL physics SOURCES roughness_test.cpp
           LIBS gonio_paints_test_util)
target_include_directories(paints_roughness_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/storage)
gonio_test(paints_particle_size_test LABEL physics SOURCES particle_size_test.cpp
           LIBS gonio_paints_test_util)
target_include_directories(paints_particle_size_test PRIVATE ${PROJECT_SOURCE_DIR}/client)
gonio_test(paints_pearl_test LABEL physics SOURCES pearl_test.cpp LIBS gonio_paints_test_util)
gonio_test(paints_energy_test LABEL physics SOURCES energy_test.cpp LIBS gonio_paints_test_util)
gonio_test(paints_determinism_test LABEL unit SOURCES determinism_test.cpp
           LIBS gonio_paints_test_util)
gonio_test(paints_depth_test LABEL physics SOURCES depth_test.cpp LIBS gonio_paints_test_util)
# Issue 9 item 2 on every paint preset at theta 0 and 60.
gonio_test(paints_depth_convergence_test LABEL physics SOURCES depth_convergence_test.cpp
           LIBS gonio_paints_test_util)
# Issue 9, time to accuracy: the opt-in ray tree (plan.scatter_splits, surface_splits) against
# the default one.
gonio_test(paints_scatter_splits_test LABEL physics SOURCES scatter_splits_test.cpp
           LIBS gonio_paints_test_util)
# Issue 31 item 1: the spectrally aware default tree against the split tree on every paint
# preset at theta 0 and 60, its ledger, and where it splits.
gonio_test(paints_spectral_splits_test LABEL physics SOURCES spectral_splits_test.cpp
           LIBS gonio_paints_test_util)
gonio_test(paints_sunglasses_test LABEL physics SOURCES sunglasses_test.cpp LIBS gonio_paints_test_util)
# Issue 10: the preset figures against closed forms (iridescent-blue's colour shift against the
# oblique transfer matrices of its platelets, paint-rough-* gloss against Walter's microfacet BRDF).
gonio_test(paints_figures_closed_form_test LABEL physics SOURCES figures_closed_form_test.cpp
           LIBS gonio_paints_test_util gonio::client)
target_include_directories(paints_figures_closed_form_test PRIVATE ${PROJECT_SOURCE_DIR}/client
                           ${PROJECT_SOURCE_DIR}/tests/storage)
# Issue 25: coated systems -- films and clear coats over and under scatterers -- against closed
# forms (tests/common/thin_stack.h) and the ledger.
gonio_test(paints_coated_systems_test LABEL physics SOURCES coated_systems_test.cpp
           LIBS gonio_paints_test_util)
target_include_directories(paints_coated_systems_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/common)
# Issue 28: the presets with real optical constants.
gonio_test(paints_metal_presets_test LABEL physics SOURCES metal_presets_test.cpp
           LIBS gonio_paints_test_util)
# Issue 32: a paint's polarimetric records (rough-top lobe polarized, body depolarized).
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
gonio_test(paints_polarimetric_test LABEL physics SOURCES polarimetric_paint_test.cpp
           LIBS gonio_paints_test_util Eigen3::Eigen)
