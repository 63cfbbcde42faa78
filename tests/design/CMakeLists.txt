# tests for client/design/ (`gonio design`, issue 29 item 3): the --vary parser and the minimiser
# on closed-form objectives (unit); recovering a thin film's optical thickness from its own
# database through the real binary, and bad input (physics, fault); the same search on a
# coordinator with two workers, digit for digit (integration).
gonio_test(design_unit_test LABEL unit SOURCES design_test.cpp LIBS gonio::design)

gonio_test(design_cli_test LABEL physics SOURCES cli_test.cpp LIBS gonio_test_common)
add_dependencies(design_cli_test gonio)

gonio_test(design_coordinator_test LABEL integration SOURCES coordinator_test.cpp
           LIBS gonio_test_common)
add_dependencies(design_coordinator_test gonio gonio-coordinator gonio-worker)

# A paint's roughness and sphere diameter from its readings by the noise-weighted response
# surface (physics; about a minute on two cores).
gonio_test(design_paint_test LABEL physics SOURCES paint_test.cpp LIBS gonio_test_common)
add_dependencies(design_paint_test gonio)
