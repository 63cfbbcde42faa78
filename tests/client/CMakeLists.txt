# tests for client/: they drive the real binaries (gonio, gonio-coordinator, gonio-worker) from
# GONIO_BIN_DIR, each in its own temporary directory.
gonio_test(client_cli_test LABEL unit SOURCES cli_test.cpp
           LIBS gonio_test_common gonio::client gonio::proto)
add_dependencies(client_cli_test gonio)

gonio_test(client_figure10_test LABEL physics SOURCES figure10_test.cpp
           LIBS gonio_test_common)
add_dependencies(client_figure10_test gonio)

gonio_test(client_end_to_end_test LABEL integration SOURCES end_to_end_test.cpp
           LIBS gonio_test_common)
add_dependencies(client_end_to_end_test gonio gonio-coordinator gonio-worker)

gonio_test(client_bad_input_test LABEL fault SOURCES bad_input_test.cpp
           LIBS gonio_test_common gonio::proto gRPC::grpc++)
add_dependencies(client_bad_input_test gonio gonio-coordinator)

gonio_test(client_download_test LABEL fault SOURCES download_test.cpp
           LIBS gonio_test_common gonio::client gonio::storage gRPC::grpc++)

gonio_test(client_bad_database_test LABEL fault SOURCES bad_database_test.cpp
           LIBS gonio_test_common SQLite::SQLite3)
add_dependencies(client_bad_database_test gonio)

gonio_test(client_remote_eval_test LABEL integration SOURCES remote_eval_test.cpp
           LIBS gonio_test_common)
add_dependencies(client_remote_eval_test gonio gonio-coordinator gonio-worker)
find_package(pugixml REQUIRED)
gonio_test(client_plot_test LABEL integration SOURCES plot_cli_test.cpp
           LIBS gonio_test_common gonio::storage PNG::PNG pugixml::pugixml)
target_include_directories(client_plot_test PRIVATE ${CMAKE_SOURCE_DIR}/tests/plot)
add_dependencies(client_plot_test gonio gonio-coordinator gonio-worker)
# `gonio render` / `gonio gallery` (issue 8): bad input, --job over gRPC, the tiny gallery.
gonio_test(client_render_cli_test LABEL integration SOURCES render_cli_test.cpp
           LIBS gonio_test_common gonio::render)
add_dependencies(client_render_cli_test gonio gonio-coordinator gonio-worker)

# Issue 30: the progress line's times.
gonio_test(client_progress_test LABEL unit SOURCES progress_test.cpp LIBS gonio::client)
target_include_directories(client_progress_test PRIVATE ${PROJECT_SOURCE_DIR}/client/cli)

# Issue 31 item 3: `gonio run --theta auto` picks incident angles where interpolation needs them.
gonio_test(client_theta_auto_test LABEL physics SOURCES theta_auto_test.cpp
           LIBS gonio_test_common gonio::storage)
add_dependencies(client_theta_auto_test gonio)
