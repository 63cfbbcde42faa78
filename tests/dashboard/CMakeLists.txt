# The web dashboard (issue 15) in headless Chromium. puppeteer-core comes from the npm registry
# (package.json, package-lock.json here) and is installed with `npm ci` into this build
# directory, never into the source tree; Chromium and node are Debian's (deploy/install-deps.sh).
find_package(nlohmann_json 3 CONFIG REQUIRED)
find_program(GONIO_NPM npm REQUIRED)

set(DASH_NODE_DIR ${CMAKE_CURRENT_BINARY_DIR}/node)
# `npm ci` runs as the first test of the dashboard's (a CTest fixture), not in the build: building
# and running gonio (the README's first command) must not need the npm registry.
add_test(NAME DashboardSetup.NpmCi
         COMMAND ${CMAKE_COMMAND} -DSRC=${CMAKE_CURRENT_SOURCE_DIR} -DDIR=${DASH_NODE_DIR}
                 -DNPM=${GONIO_NPM} -P ${CMAKE_CURRENT_SOURCE_DIR}/npm_ci.cmake)
set_tests_properties(DashboardSetup.NpmCi PROPERTIES
  FIXTURES_SETUP dashboard_node LABELS integration TIMEOUT 900)

# RUN_SERIAL: the lobe viewer is timed (ready within 3 s, issue 30), so no other test shares the
# two cores with its browser.
gonio_test(dashboard_test LABEL integration TIMEOUT 1200
  PROPERTIES FIXTURES_REQUIRED dashboard_node RUN_SERIAL TRUE
  SOURCES dashboard_test.cpp
  LIBS gonio::proto gonio_test_common PkgConfig::httplib nlohmann_json::nlohmann_json gRPC::grpc++)
add_dependencies(dashboard_test gonio-coordinator gonio-worker gonio)
target_compile_definitions(dashboard_test PRIVATE
  GONIO_DASHBOARD_E2E="${CMAKE_CURRENT_SOURCE_DIR}/e2e.js"
  GONIO_DASHBOARD_NODE_MODULES="${DASH_NODE_DIR}/node_modules"
  GONIO_DASHBOARD_SHOTS_DIR="${CMAKE_CURRENT_BINARY_DIR}/screenshots")

# The store's side of the job page and the retry button; reaches into server/ like job_store_test.
gonio_test(job_detail_test LABEL unit
  SOURCES job_detail_test.cpp
  LIBS gonio::server gonio::storage)
target_include_directories(job_detail_test PRIVATE ${CMAKE_SOURCE_DIR}/server
                                                   ${CMAKE_SOURCE_DIR}/tests/server)
