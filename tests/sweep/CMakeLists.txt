# tests for client/sweep/ (`gonio sweep`, issue 29 item 2): field paths and grids (unit); the
# thin-film sweep against Airy per bin and bad input through the real binary (physics, fault); the
# same sweep on a coordinator with two workers, byte for byte (integration).
gonio_test(sweep_grid_test LABEL unit SOURCES field_path_test.cpp grid_test.cpp
           LIBS gonio::sweep gonio::proto)

gonio_test(sweep_cli_test LABEL physics SOURCES cli_test.cpp
           LIBS gonio_test_common gonio::storage)
add_dependencies(sweep_cli_test gonio)

gonio_test(sweep_coordinator_test LABEL integration SOURCES coordinator_test.cpp
           LIBS gonio_test_common)
add_dependencies(sweep_coordinator_test gonio gonio-coordinator gonio-worker)
