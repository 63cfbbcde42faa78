# tests for worker/. The white-box tests (geometry, placement, platelet optics) see the worker's
# private headers.
gonio_test(worker_optics_test LABEL unit SOURCES optics_test.cpp LIBS gonio::worker)
gonio_test(worker_tracer_test LABEL unit SOURCES tracer_test.cpp LIBS gonio::worker)
gonio_test(worker_tracer_physics_test LABEL physics SOURCES tracer_physics_test.cpp
           LIBS gonio::worker)
gonio_test(worker_rough_surface_test LABEL unit SOURCES rough_surface_test.cpp
           LIBS gonio::worker)
target_include_directories(worker_rough_surface_test PRIVATE ${PROJECT_SOURCE_DIR}/worker)
gonio_test(worker_microstructure_test LABEL physics SOURCES microstructure_test.cpp
           LIBS gonio::worker)
gonio_test(worker_inclusions_test LABEL unit SOURCES inclusions_test.cpp LIBS gonio::worker)
target_include_directories(worker_inclusions_test PRIVATE ${PROJECT_SOURCE_DIR}/worker)
gonio_test(worker_flat_stack_test LABEL physics SOURCES flat_stack_test.cpp LIBS gonio::worker)
gonio_test(worker_polarization_test LABEL physics SOURCES polarization_test.cpp LIBS gonio::worker)
target_include_directories(worker_polarization_test PRIVATE ${PROJECT_SOURCE_DIR}/worker)
# Issue 9 item 4: a rouletted survivor's scaled field never enters a cross term.
gonio_test(worker_roulette_coherence_test LABEL physics SOURCES roulette_coherence_test.cpp
           LIBS gonio::worker)
# Issue 7: orientation averaging of one tile (SamplingPlan.azimuth_average).
gonio_test(worker_azimuth_average_test LABEL physics SOURCES azimuth_average_test.cpp
           LIBS gonio::worker)
# Issue 9: a platelet's face hit in closed form against its ray tree (SamplingPlan.platelet_trees).
gonio_test(worker_platelet_closed_form_test LABEL physics SOURCES platelet_closed_form_test.cpp
           LIBS gonio::worker)
target_include_directories(worker_platelet_closed_form_test PRIVATE ${PROJECT_SOURCE_DIR}/worker)
# Issue 9 (throughput): SampleGeometry::Next's shortcuts give the plain method's events bit for bit.
gonio_test(worker_query_shortcuts_test LABEL physics SOURCES query_shortcuts_test.cpp
           LIBS gonio::worker gonio::client)
target_include_directories(worker_query_shortcuts_test PRIVATE ${PROJECT_SOURCE_DIR}/worker)
# Issue 25: the coherent stacks' closed form against Rouard's recursion.
gonio_test(worker_stack_optics_test LABEL physics SOURCES stack_optics_test.cpp LIBS gonio::worker)
target_include_directories(worker_stack_optics_test PRIVATE ${PROJECT_SOURCE_DIR}/worker
                                                            ${PROJECT_SOURCE_DIR}/tests/common)
# Issue 28: complex, per-bin indices (metals, absorbing and dispersive films) against closed forms.
gonio_test(worker_optical_constants_trace_test LABEL physics
           SOURCES optical_constants_trace_test.cpp LIBS gonio::worker)
gonio_test(worker_dispersion_test LABEL physics SOURCES dispersion_test.cpp LIBS gonio::worker)
target_include_directories(worker_dispersion_test PRIVATE ${PROJECT_SOURCE_DIR}/worker)
# Issue 28 item 4: metallic flakes.
gonio_test(worker_flakes_test LABEL physics SOURCES flakes_test.cpp LIBS gonio::worker)
target_include_directories(worker_flakes_test PRIVATE ${PROJECT_SOURCE_DIR}/worker)
# Issue 32: polarimetric records (Mueller matrices) against closed forms.
gonio_test(worker_mueller_trace_test LABEL physics SOURCES mueller_trace_test.cpp
           LIBS gonio::worker)
# Eigen (libeigen3-dev, which Ceres brings) for the Cloude criterion's eigenvalues.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
target_link_libraries(worker_mueller_trace_test PRIVATE Eigen3::Eigen)
gonio_test(worker_mueller_query_test LABEL physics SOURCES mueller_query_test.cpp
           LIBS gonio::worker Eigen3::Eigen)
# Issue 32 item 2: the Mueller BRDF between cells (mirror symmetry, azimuth continuity, frames).
gonio_test(worker_mueller_continuity_test LABEL physics SOURCES mueller_continuity_test.cpp
           LIBS gonio::worker)
