# tests for client/plot/: the drawing of known data, decoded with libpng and parsed with pugixml.
find_package(pugixml REQUIRED)
gonio_test(plot_draw_test LABEL unit SOURCES plot_draw_test.cpp
           LIBS gonio::plot gonio_test_common PNG::PNG pugixml::pugixml)
target_include_directories(plot_draw_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
# Issue 32 item 3: gonio plot --polarization through the real binaries, the PNG read back.
find_package(nlohmann_json 3 CONFIG REQUIRED)
gonio_test(plot_polarization_test LABEL physics SOURCES plot_polarization_test.cpp
           LIBS gonio_test_common PNG::PNG nlohmann_json::nlohmann_json)
target_include_directories(plot_polarization_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
add_dependencies(plot_polarization_test gonio)
