# tests for client/plot/: the drawing of known data, decoded with libpng and parsed with pugixml.
find_package(pugixml REQUIRED)
gonio_test(plot_draw_test LABEL unit SOURCES plot_draw_test.cpp
           LIBS gonio::plot gonio_client_test_util PNG::PNG pugixml::pugixml)
target_include_directories(plot_draw_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
