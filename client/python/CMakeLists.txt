# `import gonio` (issue 12): pybind11 bindings over the C++ libraries, built into the build tree as
# the package folder ${CMAKE_CURRENT_BINARY_DIR}/gonio, importable with
#   PYTHONPATH=build/client/python
# Debian's interpreter (/usr/bin/python3) is the one that has NumPy and Matplotlib from Debian
# packages; another python3 found first on PATH (pyenv, conda) would build a module it cannot use.
if(EXISTS /usr/bin/python3)
  foreach(var Python3_EXECUTABLE Python_EXECUTABLE PYTHON_EXECUTABLE)
    if(NOT ${var})
      set(${var} /usr/bin/python3 CACHE FILEPATH "Python interpreter of the gonio module")
    endif()
  endforeach()
endif()
find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module)
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 CONFIG REQUIRED)

set(GONIO_PY_DIR ${CMAKE_CURRENT_BINARY_DIR})
set(GONIO_PY_PKG ${GONIO_PY_DIR}/gonio)

pybind11_add_module(gonio_python MODULE
  module.cpp
  database_py.cpp
  jobs_py.cpp
  colour_py.cpp
  tools_py.cpp)
set_target_properties(gonio_python PROPERTIES
  OUTPUT_NAME _gonio
  LIBRARY_OUTPUT_DIRECTORY ${GONIO_PY_PKG})
target_link_libraries(gonio_python PRIVATE
  gonio::client gonio::storage gonio::proto gonio::colour TBB::tbb gRPC::grpc++ spdlog::spdlog
  gonio::warnings)

# The pure-Python part of the package, copied beside the extension.
set(GONIO_PY_SOURCES __init__.py errors.py plot.py colour.py)
set(GONIO_PY_COPIES)
foreach(f ${GONIO_PY_SOURCES})
  add_custom_command(
    OUTPUT ${GONIO_PY_PKG}/${f}
    COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_CURRENT_SOURCE_DIR}/gonio/${f} ${GONIO_PY_PKG}/${f}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/gonio/${f})
  list(APPEND GONIO_PY_COPIES ${GONIO_PY_PKG}/${f})
endforeach()

# The protobuf Python classes (python3-protobuf), for field access to materials and plans: protoc
# names them after the .proto paths, gonio/material_pb2.py and so on, inside this package.
set(GONIO_PY_PROTOS material sampling capture service)
set(GONIO_PY_PB2)
set(GONIO_PY_PROTO_FILES)
foreach(p ${GONIO_PY_PROTOS})
  list(APPEND GONIO_PY_PB2 ${GONIO_PY_PKG}/${p}_pb2.py)
  list(APPEND GONIO_PY_PROTO_FILES ${PROJECT_SOURCE_DIR}/proto/gonio/${p}.proto)
endforeach()
add_custom_command(
  OUTPUT ${GONIO_PY_PB2}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${GONIO_PY_PKG}
  COMMAND protobuf::protoc --proto_path=${PROJECT_SOURCE_DIR}/proto --python_out=${GONIO_PY_DIR}
          ${GONIO_PY_PROTO_FILES}
  DEPENDS ${GONIO_PY_PROTO_FILES}
  COMMENT "protoc: gonio Python classes")
add_custom_target(gonio_python_files ALL DEPENDS ${GONIO_PY_COPIES} ${GONIO_PY_PB2})
add_dependencies(gonio_python gonio_python_files)

# `cmake --install`: the package where Debian's interpreter looks under the install prefix
# (PREFIX/lib/python3.X/dist-packages: on sys.path for the default prefix /usr/local).
set(GONIO_PY_INSTALL_DIR
    "lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/dist-packages"
    CACHE STRING "where `cmake --install` puts the gonio Python package, under the prefix")
install(TARGETS gonio_python LIBRARY DESTINATION ${GONIO_PY_INSTALL_DIR}/gonio)
install(FILES ${GONIO_PY_COPIES} ${GONIO_PY_PB2} DESTINATION ${GONIO_PY_INSTALL_DIR}/gonio)

# The tests: pytest under Debian's interpreter, the module found through PYTHONPATH.
if(BUILD_TESTING)
  set(GONIO_PYTEST_ENV
    "PYTHONPATH=${GONIO_PY_DIR}"
    "GONIO_BIN_DIR=${CMAKE_BINARY_DIR}/bin"
    "GONIO_SOURCE_DIR=${PROJECT_SOURCE_DIR}"
    "MPLBACKEND=Agg"
    "PYTHONDONTWRITEBYTECODE=1")
  # One ctest entry per test file, labelled by what it exercises.
  function(gonio_pytest name label file)
    add_test(NAME ${name}
             COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider
                     ${CMAKE_CURRENT_SOURCE_DIR}/tests/${file})
    set_tests_properties(${name} PROPERTIES LABELS ${label} TIMEOUT 600
                         ENVIRONMENT "${GONIO_PYTEST_ENV}")
  endfunction()
  gonio_pytest(python_database_test unit test_database.py)
  gonio_pytest(python_material_test unit test_material.py)
  gonio_pytest(python_physics_test physics test_physics.py)
  gonio_pytest(python_mueller_test physics test_mueller.py)
  gonio_pytest(python_client_test integration test_client.py)
  gonio_pytest(python_isolation_test integration test_isolation.py)
  gonio_pytest(python_tls_end_to_end_test integration test_tls_end_to_end.py)
  gonio_pytest(python_bad_input_test fault test_bad_input.py)
  gonio_pytest(python_examples_test integration test_examples.py)
  gonio_pytest(python_tools_test integration test_tools.py)
endif()
