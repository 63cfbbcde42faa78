# tests for deploy/ (issue 14): recipes against the binaries, graceful stops, the network-namespace
# three-host run and a real one-node Slurm. They drive the real binaries from GONIO_BIN_DIR.
gonio_test(deploy_recipes_test LABEL integration
  SOURCES recipes_test.cpp
  LIBS gonio_test_common)
add_dependencies(deploy_recipes_test gonio-coordinator gonio-worker)

gonio_test(deploy_graceful_stop_test LABEL fault
  SOURCES graceful_stop_test.cpp
  LIBS gonio_test_common gonio::proto gRPC::grpc++)
add_dependencies(deploy_graceful_stop_test gonio gonio-coordinator gonio-worker)

gonio_test(deploy_netns_test LABEL fault
  SOURCES netns_test.cpp
  LIBS gonio_test_common gonio::proto gRPC::grpc++)
add_dependencies(deploy_netns_test gonio gonio-coordinator gonio-worker)

gonio_test(deploy_slurm_test LABEL integration
  SOURCES slurm_test.cpp
  LIBS gonio_test_common gonio::proto gRPC::grpc++)
add_dependencies(deploy_slurm_test gonio gonio-coordinator gonio-worker)
