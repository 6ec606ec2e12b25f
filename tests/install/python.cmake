# install.python (declared in python/CMakeLists.txt): `cmake --install BUILD_DIR --component
# python` into WORK_DIR/prefix, then PYTHON imports quadmotion from <prefix>/PY_DIR (the extension
# module and the pure-Python files must both come from there) and runs one library call.
file(REMOVE_RECURSE ${WORK_DIR})
execute_process(COMMAND ${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${WORK_DIR}/prefix --component python
                RESULT_VARIABLE rc OUTPUT_QUIET ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "install.python: cmake --install --component python failed: ${err}")
endif()
if(IS_ABSOLUTE "${PY_DIR}")
  set(site "${PY_DIR}")
else()
  set(site "${WORK_DIR}/prefix/${PY_DIR}")
endif()
set(check [=[
import sys, numpy as np
site = sys.argv[1]
import quadmotion
from quadmotion import _quadmotion
for f in (quadmotion.__file__, _quadmotion.__file__):
    assert f.startswith(site), f"imported {f}, not from {site}"
data = np.array([[0, 0], [1, 0], [0, 2], [3, 3]], np.float32)
rows, dist = quadmotion.brute_force_knn(data, np.array([0.9, 0.1], np.float32), 2)
assert list(rows) == [1, 0], rows
assert "horse-vhdc" in quadmotion.builtin_markerset_names()
print("install.python: quadmotion", quadmotion.__version__, "from", site)
]=])
# From WORK_DIR: the test's own directory (build/python) holds the build tree's package.
execute_process(COMMAND ${CMAKE_COMMAND} -E env PYTHONPATH=${site} ${PYTHON} -c "${check}" ${site}
                WORKING_DIRECTORY ${WORK_DIR} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "install.python: the installed package does not import: ${out}${err}")
endif()
message(STATUS "${out}")
