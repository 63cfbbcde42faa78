# tests for storage/: the capture sphere, capture trees, merge, BRDF evaluation, the database.
gonio_test(storage_test LABEL unit
  SOURCES sphere_test.cpp capture_tree_test.cpp brdf_test.cpp database_test.cpp
  LIBS gonio::storage SQLite::SQLite3)
