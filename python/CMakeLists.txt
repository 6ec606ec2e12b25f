# The Python module `quadmotion` (pybind11 over the core library) and its pure-Python parts
# (quadmotion.dask, quadmotion.dlc). Built against /usr/bin/python3 (Debian's, with Debian's
# numpy) unless Python3_EXECUTABLE says otherwise: a pyenv python first on PATH has none of
# the packages. The package is laid out in ${CMAKE_BINARY_DIR}/python/quadmotion, so
# PYTHONPATH=build/python imports it straight from the build tree.
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Python the module is built for")
endif()
find_package(Python3 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 2.6 CONFIG REQUIRED)

set(QUADMOTION_PY_DIR ${CMAKE_BINARY_DIR}/python/quadmotion)

pybind11_add_module(_quadmotion NO_EXTRAS
  src/module.cpp
  src/bind_io.cpp
  src/bind_db.cpp
  src/bind_index.cpp
  src/bind_recognition.cpp
  src/bind_reconstruction.cpp
  src/bind_video.cpp)
target_link_libraries(_quadmotion PRIVATE quadmotion::quadmotion nlohmann_json::nlohmann_json)
target_include_directories(_quadmotion PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
# The bindings only marshal arguments (the work is in the library, built -O3): -O1 keeps their
# pybind11-heavy translation units quick to compile.
target_compile_options(_quadmotion PRIVATE -Wall -Wextra -O1)
set_target_properties(_quadmotion PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${QUADMOTION_PY_DIR})

# The pure-Python files, copied next to the extension (listed, not globbed).
set(QUADMOTION_PY_FILES
  quadmotion/__init__.py
  quadmotion/dask.py
  quadmotion/dlc.py
  quadmotion/_quadmotion.pyi
  quadmotion/py.typed)
set(QUADMOTION_PY_OUTPUTS)
foreach(f ${QUADMOTION_PY_FILES})
  add_custom_command(OUTPUT ${CMAKE_BINARY_DIR}/python/${f}
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/${f} ${CMAKE_BINARY_DIR}/python/${f}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${f})
  list(APPEND QUADMOTION_PY_OUTPUTS ${CMAKE_BINARY_DIR}/python/${f})
endforeach()
add_custom_target(quadmotion_python ALL DEPENDS ${QUADMOTION_PY_OUTPUTS} _quadmotion)

# `cmake --install` puts the package where that Python finds it: its platlib for the install
# prefix. Debian's Python keeps /usr/local/lib/python3.X/dist-packages on sys.path (its
# posix_local scheme, the default prefix /usr/local); any other prefix gets the standard
# <prefix>/lib/python3.X/site-packages, which goes on PYTHONPATH.
if(NOT DEFINED QUADMOTION_PYTHON_INSTALL_DIR)
  execute_process(
    COMMAND ${Python3_EXECUTABLE} -c [=[
import sys, sysconfig
prefix = sys.argv[1].rstrip("/")
if "posix_local" in sysconfig.get_scheme_names() and prefix.endswith("/local"):
    print(sysconfig.get_path("platlib", "posix_local", vars={"base": prefix[:-6], "platbase": prefix[:-6]}))
else:
    print(sysconfig.get_path("platlib", "posix_prefix", vars={"base": prefix, "platbase": prefix}))
]=] ${CMAKE_INSTALL_PREFIX}
    OUTPUT_VARIABLE QUADMOTION_PYTHON_INSTALL_DIR OUTPUT_STRIP_TRAILING_WHITESPACE)
endif()
# Relative to the prefix, so that `cmake --install build --prefix DIR` moves it along.
string(FIND "${QUADMOTION_PYTHON_INSTALL_DIR}" "${CMAKE_INSTALL_PREFIX}/" QUADMOTION_PY_AT)
if(QUADMOTION_PY_AT EQUAL 0)
  file(RELATIVE_PATH QUADMOTION_PYTHON_INSTALL_DIR "${CMAKE_INSTALL_PREFIX}" "${QUADMOTION_PYTHON_INSTALL_DIR}")
endif()
message(STATUS "quadmotion: the Python package installs into <prefix>/${QUADMOTION_PYTHON_INSTALL_DIR}")
install(TARGETS _quadmotion LIBRARY DESTINATION ${QUADMOTION_PYTHON_INSTALL_DIR}/quadmotion COMPONENT python)
foreach(f ${QUADMOTION_PY_FILES})
  install(FILES ${CMAKE_CURRENT_SOURCE_DIR}/${f} DESTINATION ${QUADMOTION_PYTHON_INSTALL_DIR}/quadmotion
          COMPONENT python)
endforeach()

# The pytest suite, one CTest test per file so that ctest -j runs them side by side. pytest's
# exit code 5 (no test collected) fails the test like any other non-zero code.
if(QUADMOTION_BUILD_TESTS)
  set(QUADMOTION_PY_TESTS io db index recognition reconstruction video dask stubs)
  foreach(t ${QUADMOTION_PY_TESTS})
    add_test(NAME python.${t}
      COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider -rs
              ${CMAKE_SOURCE_DIR}/tests/python/test_${t}.py
      WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
    set_tests_properties(python.${t} PROPERTIES TIMEOUT 900
      ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;QUADMOTION_CLI=$<TARGET_FILE:quadmotion_cli>;QUADMOTION_SHARED_DATA=${QUADMOTION_SHARED_DATA};QUADMOTION_SOURCE_DIR=${CMAKE_SOURCE_DIR}")
  endforeach()
  # install.python: the python component of `cmake --install` into a fresh prefix, and the
  # package imported from there (not from the build tree) by the Python it was built for.
  add_test(NAME install.python
    COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${CMAKE_BINARY_DIR} -DWORK_DIR=${CMAKE_BINARY_DIR}/install-python-test
            -DPYTHON=${Python3_EXECUTABLE} -DPY_DIR=${QUADMOTION_PYTHON_INSTALL_DIR}
            -P ${CMAKE_SOURCE_DIR}/tests/install/python.cmake)
  set_tests_properties(install.python PROPERTIES TIMEOUT 300)
endif()
