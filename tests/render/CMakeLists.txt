# tests for client/render/: the spectral renderer's physics, without the CLI.
gonio_test(render_physics_test LABEL physics SOURCES render_physics_test.cpp
           LIBS gonio::render gonio::storage)
gonio_test(render_database_test LABEL physics SOURCES render_database_test.cpp
           LIBS gonio::render gonio::storage gonio::worker gonio::colour)
# Issue 30: rendering to a noise target, and the speckle measure.
gonio_test(render_noise_test LABEL physics SOURCES render_noise_test.cpp
           LIBS gonio::render gonio::storage)
# Issue 32: polarized rendering (Stokes images, a polarizer) through Mueller BRDFs.
gonio_test(render_stokes_test LABEL physics SOURCES render_stokes_test.cpp
           LIBS gonio::render gonio::storage gonio::worker gonio::colour)
