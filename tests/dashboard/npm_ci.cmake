# The dashboard test's puppeteer-core, from package-lock.json, into DIR/node_modules (never into
# the source tree): `npm ci` unless DIR already holds this lock file's install.
#   cmake -DSRC=tests/dashboard -DDIR=BUILD/tests/dashboard/node -DNPM=npm -P npm_ci.cmake
set(stamp ${DIR}/node_modules/.gonio-npm-ci)
if(EXISTS ${stamp} AND NOT ${SRC}/package-lock.json IS_NEWER_THAN ${stamp})
  message(STATUS "puppeteer-core already installed in ${DIR}")
  return()
endif()
file(MAKE_DIRECTORY ${DIR})
file(COPY ${SRC}/package.json ${SRC}/package-lock.json DESTINATION ${DIR})
# The Chromium is Debian's: puppeteer-core downloads no browser.
set(ENV{PUPPETEER_SKIP_DOWNLOAD} 1)
execute_process(COMMAND ${NPM} ci --no-audit --no-fund --loglevel=error --prefix ${DIR}
                RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "npm ci in ${DIR} failed (${rc}): the dashboard test needs the npm registry "
                      "for puppeteer-core")
endif()
file(TOUCH ${stamp})
