# The Python package form2fit: the extension form2fit._core (pybind11 over the C++ libraries)
# and the package's Python files, in BUILD/python/form2fit (PYTHONPATH=BUILD/python
# /usr/bin/python3) and installed into PREFIX/lib/python3/dist-packages (Debian's Python).
# Debian's interpreter explicitly: `python3` on the PATH may be another that cannot see Debian's
# numpy and torch.
set(Python_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "The Python the package is built for (Debian's)")
set(PYBIND11_FINDPYTHON ON)
find_package(Python 3.11 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 2.10 CONFIG REQUIRED)

set(package_dir ${CMAKE_CURRENT_BINARY_DIR}/form2fit)
file(GLOB py_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc)
pybind11_add_module(form2fit_python MODULE NO_EXTRAS ${py_srcs})
# One translation unit: pybind11's headers parsed once (docs/BENCHMARKS.md, "A full fresh build").
set_target_properties(form2fit_python PROPERTIES OUTPUT_NAME _core LIBRARY_OUTPUT_DIRECTORY ${package_dir}
                      UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 0)
target_link_libraries(form2fit_python PRIVATE form2fit_eval form2fit_learn)

# The package's own files, linked so that edits show without a build.
file(MAKE_DIRECTORY ${package_dir})
file(GLOB py_files CONFIGURE_DEPENDS RELATIVE ${CMAKE_CURRENT_SOURCE_DIR}/form2fit ${CMAKE_CURRENT_SOURCE_DIR}/form2fit/*)
foreach(f ${py_files})
  file(CREATE_LINK ${CMAKE_CURRENT_SOURCE_DIR}/form2fit/${f} ${package_dir}/${f} SYMBOLIC)
endforeach()

set(python_install_dir lib/python3/dist-packages/form2fit)
install(TARGETS form2fit_python LIBRARY DESTINATION ${python_install_dir})
install(DIRECTORY form2fit/ DESTINATION ${python_install_dir} PATTERN "__pycache__" EXCLUDE)

# pytest through ctest (the README's test command), one test per file so -j2 runs them side by side.
file(GLOB py_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_*.py)
foreach(t ${py_tests})
  get_filename_component(stem ${t} NAME_WE)
  add_test(NAME python_${stem} COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider ${t})
  set_tests_properties(python_${stem} PROPERTIES LABELS "python"
                       ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1;PYTHONPATH=${CMAKE_CURRENT_BINARY_DIR};FORM2FIT_CLI=${CMAKE_BINARY_DIR}/form2fit;FORM2FIT_SOURCE_DIR=${CMAKE_SOURCE_DIR};FORM2FIT_ALOE_DIR=${CMAKE_BINARY_DIR}/third_party/middlebury-aloe")
endforeach()
