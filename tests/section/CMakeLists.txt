# tests for client/section/ (`gonio section`, issue 30 item 4): the drawing read back with libpng
# at the positions the worker's placement gives (gonio::worker's microstructure.h), the SVG parsed
# with pugixml, bad options, and the command through the real binary.
find_package(pugixml REQUIRED)
gonio_test(section_test LABEL unit SOURCES section_test.cpp
           LIBS gonio::section gonio::worker gonio::proto gonio_test_common PNG::PNG
                pugixml::pugixml)
target_include_directories(section_test PRIVATE ${CMAKE_SOURCE_DIR}/tests/plot)
add_dependencies(section_test gonio)
