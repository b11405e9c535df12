# The Python module `ginnet`: the extension _ginnet (src/python/*.cpp, pybind11) and the package files of
# python/ginnet, assembled in build/python/ginnet; its pytest suites (tests/python) and examples in CTest.
# Included from CMakeLists.txt after the libraries; without pybind11 or Python's headers: a message, no module.

# Debian's python3, not one found first on PATH (pyenv): python3-numpy and python3-pytest are its modules, and
# `cmake --install` puts the package where it looks. -DPython_EXECUTABLE=... picks another.
if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "The Python the module is built for")
endif()
set(PYBIND11_FINDPYTHON ON)  # pybind11 through CMake's FindPython (Interpreter, Development.Module)
find_package(Python 3 COMPONENTS Interpreter Development.Module QUIET)
if(Python_FOUND)
  find_package(pybind11 CONFIG QUIET)
endif()
if(NOT Python_FOUND OR NOT pybind11_FOUND)
  set(grasp_py_missing "")
  if(NOT Python_FOUND)
    list(APPEND grasp_py_missing "Python 3 headers (python3-dev)")
  endif()
  if(NOT pybind11_FOUND)
    list(APPEND grasp_py_missing "pybind11 (pybind11-dev)")
  endif()
  message(STATUS "Python module: not built (missing: ${grasp_py_missing})")
  return()
endif()
message(STATUS "Python module: ginnet for ${Python_EXECUTABLE} ${Python_VERSION}, pybind11 ${pybind11_VERSION}")

set(GRASP_PYTHON_DIR ${CMAKE_BINARY_DIR}/python)  # PYTHONPATH=build/python
file(GLOB grasp_py_srcs CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/python/*.cpp)
pybind11_add_module(_ginnet ${grasp_py_srcs})
target_link_libraries(_ginnet PRIVATE grasp_train grasp_app grasp_eval grasp_nn)
set_target_properties(_ginnet PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${GRASP_PYTHON_DIR}/ginnet)

# The pure-Python files beside the extension, copied at build time (an edit is picked up by the next build).
file(GLOB grasp_py_pkg CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/python/ginnet/*.py ${PROJECT_SOURCE_DIR}/python/ginnet/*.pyi
     ${PROJECT_SOURCE_DIR}/python/ginnet/py.typed)
set(grasp_py_pkg_out "")
foreach(f ${grasp_py_pkg})
  get_filename_component(n ${f} NAME)
  add_custom_command(OUTPUT ${GRASP_PYTHON_DIR}/ginnet/${n} COMMAND ${CMAKE_COMMAND} -E copy ${f} ${GRASP_PYTHON_DIR}/ginnet/${n}
                     DEPENDS ${f} COMMENT "ginnet: python/ginnet/${n}")
  list(APPEND grasp_py_pkg_out ${GRASP_PYTHON_DIR}/ginnet/${n})
endforeach()
add_custom_target(ginnet_py ALL DEPENDS ${grasp_py_pkg_out})
add_dependencies(_ginnet ginnet_py)

# cmake --install: the package where that Python finds it (Debian: /usr/local/lib/python3.X/dist-packages).
set(GRASP_PYTHON_INSTALL_DIR "lib/python${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}/dist-packages"
    CACHE STRING "Where cmake --install puts the ginnet package, relative to CMAKE_INSTALL_PREFIX")
install(TARGETS _ginnet LIBRARY DESTINATION ${GRASP_PYTHON_INSTALL_DIR}/ginnet)
install(FILES ${grasp_py_pkg} DESTINATION ${GRASP_PYTHON_INSTALL_DIR}/ginnet)

if(GRASP_BUILD_TESTS)
  enable_testing()
  # tests/python through pytest (test_examples runs examples/*.py); shared data as the C++ tests read it (GRASP_SHARED_DIR,
  # GRASP_REQUIRE_SHARED pass through the environment). GRASP_BINARY: the CLI the parity tests compare with.
  set(grasp_py_env "PYTHONPATH=${GRASP_PYTHON_DIR}" "GRASP_BINARY=$<TARGET_FILE:grasp>"
      "GRASP_SOURCE_DIR=${PROJECT_SOURCE_DIR}" "GRASP_BUILD_DIR=${CMAKE_BINARY_DIR}" "OMP_WAIT_POLICY=passive")
  file(GLOB grasp_py_tests CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tests/python/test_*.py)
  foreach(t ${grasp_py_tests})
    get_filename_component(suite ${t} NAME_WE)
    string(REGEX REPLACE "^test_" "" suite ${suite})
    add_test(NAME Python.${suite} COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider ${t}
             WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
    set_tests_properties(Python.${suite} PROPERTIES TIMEOUT 900 ENVIRONMENT "${grasp_py_env}")
  endforeach()
endif()
