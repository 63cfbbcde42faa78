# tests for worker/
gonio_test(worker_optics_test LABEL unit SOURCES optics_test.cpp LIBS gonio::worker)
gonio_test(worker_tracer_test LABEL unit SOURCES tracer_test.cpp LIBS gonio::worker)
gonio_test(worker_tracer_physics_test LABEL physics SOURCES tracer_physics_test.cpp
           LIBS gonio::worker)
