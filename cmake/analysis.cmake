# The Python analysis tests (analysis/tests), run by the system interpreter, which has Debian's
# numpy, h5py, matplotlib, Pillow, scipy and pytest, against the evowalk binary built here.

find_program(EVOWALK_PYTHON python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT EVOWALK_PYTHON)
  message(FATAL_ERROR "The analysis tests need /usr/bin/python3: apt-get install python3")
endif()

execute_process(
  COMMAND ${EVOWALK_PYTHON} -c "import h5py, numpy, matplotlib, PIL, pytest, scipy"
  RESULT_VARIABLE evowalk_python_modules
  ERROR_VARIABLE evowalk_python_error
  OUTPUT_QUIET)
if(NOT evowalk_python_modules EQUAL 0)
  string(REGEX MATCH "No module named [^\n]+" evowalk_python_error "${evowalk_python_error}")
  message(FATAL_ERROR
    "${EVOWALK_PYTHON} lacks a module the analysis tests need (${evowalk_python_error}): "
    "apt-get install python3-h5py python3-numpy python3-matplotlib python3-pil python3-pytest python3-scipy")
endif()

# -rs lists every skipped test with its reason. A session that skipped any test, and failed none,
# exits EVOWALK_SKIP_RETURN_CODE (analysis/tests/conftest.py), which CTest reports as skipped.
add_test(NAME analysis
  COMMAND ${EVOWALK_PYTHON} -m pytest -q -rs -p no:cacheprovider ${CMAKE_SOURCE_DIR}/analysis/tests
  WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
set_tests_properties(analysis PROPERTIES
  ENVIRONMENT "EVOWALK=$<TARGET_FILE:evowalk>;EVOWALK_SKIP_RETURN_CODE=77"
  SKIP_RETURN_CODE 77
  LABELS python
  TIMEOUT 300)
