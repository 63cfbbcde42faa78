# Every C++ source follows .clang-format (deploy/format.sh applies it).
add_test(NAME Format.SourcesFollowClangFormat
         COMMAND ${CMAKE_SOURCE_DIR}/deploy/format.sh --check)
set_tests_properties(Format.SourcesFollowClangFormat PROPERTIES LABELS unit TIMEOUT 300)
