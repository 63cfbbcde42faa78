# tests for client/instruments/ (`gonio measure`, issue 29): CIEDE2000 against Sharma, Wu and Dalal's
# published pairs and the 10 degree observer (unit); gloss, multi-angle colour and the flop index of
# traced databases against Fresnel, Airy and a Lambertian's closed form (physics); the command
# through the real binary (fault).
gonio_test(instruments_colour_test LABEL unit SOURCES colour_test.cpp LIBS gonio::colour)

gonio_test(instruments_physics_test LABEL physics SOURCES gloss_test.cpp measure_test.cpp haze_test.cpp
           LIBS gonio_test_common gonio::instruments gonio::storage gonio::colour)
add_dependencies(instruments_physics_test gonio)

gonio_test(instruments_cli_test LABEL fault SOURCES cli_test.cpp LIBS gonio_test_common)
add_dependencies(instruments_cli_test gonio)
