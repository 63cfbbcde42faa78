# tests for proto/: the optical constants (issue 28) -- their forms, the shipped tables against
# the literature, and the refusals at submit that name the field.
gonio_test(proto_optical_constants_test LABEL unit SOURCES optical_constants_test.cpp
           LIBS gonio::proto)
