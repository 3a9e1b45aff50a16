# The Python package `hec` (python/hec/__init__.py) and its pybind11 extension hec._core, built
# into <build>/python/hec/ so that PYTHONPATH=<build>/python imports it; `cmake --install
# <build> --component python` puts the package into the interpreter's site-packages (see
# docs/library.md). Debian's interpreter, pybind11, numpy and pytest (cmake/setup.sh).
if(NOT Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3)  # where Debian's numpy is, whatever else is on PATH
endif()
find_package(Python3 COMPONENTS Interpreter Development.Module)
find_package(pybind11 CONFIG)
if(NOT Python3_FOUND OR NOT pybind11_FOUND)
  message(STATUS "hec: no Python module (needs python3-dev and pybind11-dev)")
  return()
endif()

set(HEC_PYTHON_DIR ${CMAKE_BINARY_DIR}/python/hec)
pybind11_add_module(hec_python MODULE hec_python.cpp)
target_link_libraries(hec_python PRIVATE hec_core)
set_target_properties(hec_python PROPERTIES OUTPUT_NAME _core LIBRARY_OUTPUT_DIRECTORY ${HEC_PYTHON_DIR})
add_custom_command(OUTPUT ${HEC_PYTHON_DIR}/__init__.py
                   COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_CURRENT_SOURCE_DIR}/hec/__init__.py ${HEC_PYTHON_DIR}/__init__.py
                   DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/hec/__init__.py VERBATIM)
add_custom_target(hec_python_package ALL DEPENDS ${HEC_PYTHON_DIR}/__init__.py hec_python)

execute_process(COMMAND ${Python3_EXECUTABLE} -c "import sysconfig; print(sysconfig.get_path('platlib'))"
                OUTPUT_VARIABLE hec_python_site OUTPUT_STRIP_TRAILING_WHITESPACE)
set(HEC_PYTHON_INSTALL_DIR ${hec_python_site} CACHE PATH "Where `cmake --install --component python` puts the package")
install(TARGETS hec_python LIBRARY DESTINATION ${HEC_PYTHON_INSTALL_DIR}/hec COMPONENT python EXCLUDE_FROM_ALL)
install(FILES hec/__init__.py DESTINATION ${HEC_PYTHON_INSTALL_DIR}/hec COMPONENT python EXCLUDE_FROM_ALL)

# pytest (tests/python) inside ctest, so inside `make test`.
add_test(NAME python_module
         COMMAND ${CMAKE_COMMAND} -E env PYTHONPATH=${CMAKE_BINARY_DIR}/python HEC_CLI=$<TARGET_FILE:hec>
                 HEC_SOURCE_DIR=${PROJECT_SOURCE_DIR}
                 ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${PROJECT_SOURCE_DIR}/tests/python)

# `pip install --no-build-isolation .` (pyproject.toml, setup.py) into a fresh venv, reusing this
# build tree, and the same pytest suite against the installed package.
add_test(NAME python_pip_install
         COMMAND ${PROJECT_SOURCE_DIR}/tests/python/pip_install.sh ${CMAKE_BINARY_DIR} ${PROJECT_SOURCE_DIR} $<TARGET_FILE:hec>)
