# tests for client/fit/ (`gonio fit`, issue 11): the model against closed forms and the Walter
# reference of tests/storage/walter.h, the solver on synthetic data, fits of traced presets, and
# the command through the real binary.
gonio_test(fit_model_test LABEL physics SOURCES model_test.cpp synthetic_fit_test.cpp
           LIBS gonio::fit gonio::storage)
target_include_directories(fit_model_test PRIVATE ${CMAKE_SOURCE_DIR}/tests/storage)

gonio_test(fit_database_test LABEL physics SOURCES database_fit_test.cpp
           LIBS gonio_test_common gonio::fit gonio::storage)
add_dependencies(fit_database_test gonio)

gonio_test(fit_cli_test LABEL fault SOURCES cli_test.cpp
           LIBS gonio_test_common gonio::storage)
add_dependencies(fit_cli_test gonio)
