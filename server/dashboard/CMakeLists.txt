# The coordinator's web dashboard (issue 15): cpp-httplib (PkgConfig::httplib, found at the top
# level), pages and three.js embedded at build time.

# three.js r111 from Debian's libjs-three: the library and its OrbitControls (examples/js).
set(GONIO_THREE_DIR /usr/share/javascript/three CACHE PATH "Debian libjs-three's directory")
find_file(GONIO_THREE_JS three.min.js PATHS ${GONIO_THREE_DIR} NO_DEFAULT_PATH REQUIRED)
find_file(GONIO_ORBIT_JS OrbitControls.js PATHS ${GONIO_THREE_DIR}/examples/js/controls
          NO_DEFAULT_PATH REQUIRED)

set(GONIO_DASHBOARD_FILES
  ${CMAKE_CURRENT_SOURCE_DIR}/static/index.html
  ${CMAKE_CURRENT_SOURCE_DIR}/static/login.html
  ${CMAKE_CURRENT_SOURCE_DIR}/static/app.js
  ${CMAKE_CURRENT_SOURCE_DIR}/static/viewer.js
  ${CMAKE_CURRENT_SOURCE_DIR}/static/style.css
  ${GONIO_THREE_JS}
  ${GONIO_ORBIT_JS})
set(GONIO_ASSETS_CPP ${CMAKE_CURRENT_BINARY_DIR}/dashboard_assets.cpp)
add_custom_command(
  OUTPUT ${GONIO_ASSETS_CPP}
  COMMAND ${CMAKE_COMMAND} "-DFILES=${GONIO_DASHBOARD_FILES}" -DOUT=${GONIO_ASSETS_CPP}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/embed_assets.cmake
  DEPENDS ${GONIO_DASHBOARD_FILES} ${CMAKE_CURRENT_SOURCE_DIR}/cmake/embed_assets.cmake
  COMMENT "Embedding the dashboard's static files"
  VERBATIM)

find_package(ZLIB REQUIRED)
add_library(gonio_dashboard dashboard.cpp ${GONIO_ASSETS_CPP})
add_library(gonio::dashboard ALIAS gonio_dashboard)
target_include_directories(gonio_dashboard PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                           PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(gonio_dashboard
  PUBLIC gonio::server
  PRIVATE gonio::colour gonio::json gonio::proto PkgConfig::httplib spdlog::spdlog OpenSSL::Crypto ZLIB::ZLIB
          gonio::warnings)
