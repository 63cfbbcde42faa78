# The web dashboard (issue 15) in headless Chromium. puppeteer-core comes from the npm registry
# (package.json, package-lock.json here) and is installed with `npm ci` into this build
# directory, never into the source tree; Chromium and node are Debian's (deploy/install-deps.sh).
find_package(nlohmann_json 3 CONFIG REQUIRED)
find_program(GONIO_NPM npm REQUIRED)

set(DASH_NODE_DIR ${CMAKE_CURRENT_BINARY_DIR}/node)
set(DASH_NODE_STAMP ${DASH_NODE_DIR}/node_modules/.gonio-npm-ci)
add_custom_command(
  OUTPUT ${DASH_NODE_STAMP}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${DASH_NODE_DIR}
  COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_CURRENT_SOURCE_DIR}/package.json
          ${CMAKE_CURRENT_SOURCE_DIR}/package-lock.json ${DASH_NODE_DIR}
  # The Chromium is Debian's: puppeteer-core downloads no browser.
  COMMAND ${CMAKE_COMMAND} -E env PUPPETEER_SKIP_DOWNLOAD=1
          ${GONIO_NPM} ci --no-audit --no-fund --loglevel=error --prefix ${DASH_NODE_DIR}
  COMMAND ${CMAKE_COMMAND} -E touch ${DASH_NODE_STAMP}
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/package.json ${CMAKE_CURRENT_SOURCE_DIR}/package-lock.json
  COMMENT "npm ci: puppeteer-core for the dashboard test"
  VERBATIM)
add_custom_target(dashboard_node_modules DEPENDS ${DASH_NODE_STAMP})

gonio_test(dashboard_test LABEL integration TIMEOUT 1200
  SOURCES dashboard_test.cpp
  LIBS gonio::proto gonio_test_common PkgConfig::httplib nlohmann_json::nlohmann_json gRPC::grpc++)
add_dependencies(dashboard_test dashboard_node_modules gonio-coordinator gonio-worker gonio)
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
