# tests for client/export/ (issue 11): the writers against readers written here from the formats'
# published descriptions, and `gonio export` through the real binary. Databases come from the
# real `gonio run` with small ray counts.
find_package(pugixml REQUIRED)
gonio_test(export_test LABEL physics SOURCES export_test.cpp
           LIBS gonio::export gonio::storage gonio_test_common pugixml::pugixml)
target_include_directories(export_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
add_dependencies(export_test gonio)
gonio_test(export_cli_test LABEL unit SOURCES export_cli_test.cpp
           LIBS gonio_test_common pugixml::pugixml)
target_include_directories(export_cli_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
add_dependencies(export_cli_test gonio)
gonio_test(pbsdf_test LABEL physics SOURCES pbsdf_test.cpp
           LIBS gonio::export gonio::storage gonio_test_common)
target_include_directories(pbsdf_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
add_dependencies(pbsdf_test gonio)
