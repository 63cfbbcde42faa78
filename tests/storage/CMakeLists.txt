# tests for storage/: the capture sphere, capture trees, Tr/Tt, merge, interpolation, sampling,
# the database. The physics tests trace real jobs with gonio::worker.
gonio_test(storage_test LABEL unit
  SOURCES sphere_test.cpp capture_tree_test.cpp brdf_test.cpp database_test.cpp
  LIBS gonio::storage SQLite::SQLite3)
gonio_test(storage_transform_test LABEL unit SOURCES transform_test.cpp LIBS gonio::storage)
# The triangle cubature the query's flux normalisation uses.
gonio_test(storage_cubature_test LABEL unit SOURCES cubature_test.cpp LIBS gonio::storage)
gonio_test(storage_physics_test LABEL physics SOURCES sphere_physics_test.cpp
  LIBS gonio::storage gonio::worker)
gonio_test(storage_interpolation_test LABEL physics SOURCES interpolation_test.cpp
  LIBS gonio::storage gonio::worker)
gonio_test(storage_sampling_test LABEL physics SOURCES sampling_test.cpp
  LIBS gonio::storage gonio::worker)
# Issue 31 item 2: the capture's own error and SamplingPlan.target_error's rounds.
gonio_test(storage_capture_error_test LABEL physics SOURCES capture_error_test.cpp
  LIBS gonio::storage gonio::worker)
# The sphere through the real CLI (`gonio run`, `albedo`, `eval`, `info`) and a sqlite3 shell.
gonio_test(storage_cli_test LABEL integration SOURCES cli_test.cpp
  LIBS gonio_test_common gonio::storage)
add_dependencies(storage_cli_test gonio)
# Issue 26 item 4: the orientation a database records, and a fixed single azimuth not turned.
gonio_test(storage_orientation_test LABEL unit SOURCES orientation_test.cpp
  LIBS gonio::storage SQLite::SQLite3)
# storage::BrdfQuery, the renderer's interface, against the sphere's own evaluation.
gonio_test(storage_query_test LABEL unit SOURCES query_test.cpp LIBS gonio::storage gonio::worker)
# Issue 7: BrdfQuery's point values against Walter et al. 2007 (reflected and transmitted lobes,
# in the flanks and between samples), reciprocity and continuity; traced.
gonio_test(storage_query_physics_test LABEL physics SOURCES query_physics_test.cpp
  LIBS gonio::storage gonio::worker)
# Issue 26 item 1: point values continuous in the outgoing direction inside a sphere; traced.
gonio_test(storage_query_continuity_test LABEL physics SOURCES query_continuity_test.cpp
  LIBS gonio::storage gonio::worker)
# Issue 26 item 3: between samples the albedo is the integral of eval, near a direct trace.
gonio_test(storage_query_energy_test LABEL physics SOURCES query_energy_test.cpp
  LIBS gonio::storage gonio::worker)
# Issue 7: a Lambertian reflector and a diffuse transmitter through `gonio eval`, up to 89 deg.
gonio_test(storage_query_cli_test LABEL physics SOURCES query_cli_test.cpp
  LIBS gonio_test_common gonio::storage)
add_dependencies(storage_query_cli_test gonio)
# Issue 32: gonio run --polarimetric and gonio eval --mueller --json.
gonio_test(storage_mueller_cli_test LABEL integration SOURCES mueller_cli_test.cpp
  LIBS gonio_test_common)
add_dependencies(storage_mueller_cli_test gonio)
# Issue 9 item 3: the subdivision's significance test sees structure in hue alone.
gonio_test(storage_colour_guard_test LABEL unit SOURCES colour_guard_test.cpp LIBS gonio::storage)
# Issue 26: the BTDF of a rough glass half-space (alpha 0.15, n 1.5) against Walter's; traced.
gonio_test(storage_rough_glass_btdf_test LABEL physics SOURCES rough_glass_btdf_test.cpp
  LIBS gonio::storage gonio::worker)
