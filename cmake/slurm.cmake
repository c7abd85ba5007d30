# The Slurm tests (tests/slurm): jobs/slurm/*.sbatch on a real two-node Slurm that the tests
# start and stop themselves. One CTest test for the whole file, because the cluster is started
# once per pytest session. It skips, and CTest reports it skipped, where Slurm is not installed
# or the tests do not run as root; CTest also reports it skipped when only some of its cases
# skipped (test_time_limit_stops_the_run without EVOWALK_SLURM_SLOW=1), and -rsxX lists them.
#
# Not registered in sanitizer builds: the tests exercise the batch scripts and Slurm, which an
# instrumented evowalk would only slow down (and Open MPI's plugins trip LeakSanitizer).

if(EVOWALK_SANITIZE)
  return()
endif()

if(NOT DEFINED EVOWALK_PYTHON)
  # Debian's interpreter: python3-h5py, python3-numpy and python3-pytest belong to it.
  find_program(EVOWALK_PYTHON python3 PATHS /usr/bin NO_DEFAULT_PATH REQUIRED)
endif()

add_test(NAME slurm
  COMMAND ${EVOWALK_PYTHON} -m pytest -p no:cacheprovider -v -rsxX
          --basetemp=${CMAKE_BINARY_DIR}/slurm-tests
          ${PROJECT_SOURCE_DIR}/tests/slurm
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(slurm PROPERTIES
  ENVIRONMENT "EVOWALK=$<TARGET_FILE:evowalk>;EVOWALK_SKIP_RETURN_CODE=77"
  LABELS slurm
  # Its jobs use every CPU and its waits have deadlines: nothing else should run beside it.
  RUN_SERIAL TRUE
  # About three minutes here; each wait in the tests has its own, shorter deadline.
  TIMEOUT 900
  # A session that skipped a test and failed none exits EVOWALK_SKIP_RETURN_CODE
  # (tests/slurm/conftest.py).
  SKIP_RETURN_CODE 77)
