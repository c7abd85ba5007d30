# What `cmake --install` puts under the prefix: the binary in bin/, the shipped jobs in
# share/evowalk/jobs, the analysis as the package evowalk_analysis of the system interpreter, and
# the user documentation in share/doc/evowalk. Each list is read from the source tree, not
# written here; tests/install checks every file of it.

include(GNUInstallDirs)

install(TARGETS evowalk RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# The launcher finds the program in ../libexec/evowalk (src/app/launcher.cpp).
install(TARGETS evowalk-main RUNTIME DESTINATION ${CMAKE_INSTALL_LIBEXECDIR}/evowalk)

set(EVOWALK_INSTALL_JOBSDIR ${CMAKE_INSTALL_DATADIR}/evowalk/jobs)
# Every file of jobs/ (job files, the task suite, the studies, the Slurm scripts), as it is in the
# source tree, executables executable; but jobs/quickstart.sh, which builds evowalk from a
# checkout and means nothing in an install. Read at install time, so a new file needs no line
# here; tests/install fails for a file of jobs/ that is not installed.
install(DIRECTORY jobs/ DESTINATION ${EVOWALK_INSTALL_JOBSDIR} USE_SOURCE_PERMISSIONS
        REGEX "/jobs/quickstart\\.sh$" EXCLUDE REGEX "/__pycache__$" EXCLUDE)

# The user documentation, laid out as in the source tree (README.md, DEVELOPERS.md, docs/ with
# its images, and the READMEs of jobs/, jobs/slurm/ and analysis/), so that the links between
# the pages resolve in the install too: tests/install checks every one.
file(GLOB evowalk_docs CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/docs/*.md)
file(GLOB evowalk_doc_images CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/docs/images/*.png)
install(FILES README.md DEVELOPERS.md DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(FILES ${evowalk_docs} DESTINATION ${CMAKE_INSTALL_DOCDIR}/docs)
install(FILES ${evowalk_doc_images} DESTINATION ${CMAKE_INSTALL_DOCDIR}/docs/images)
install(FILES jobs/README.md DESTINATION ${CMAKE_INSTALL_DOCDIR}/jobs)
install(FILES jobs/slurm/README.md DESTINATION ${CMAKE_INSTALL_DOCDIR}/jobs/slurm)
install(FILES analysis/README.md DESTINATION ${CMAKE_INSTALL_DOCDIR}/analysis)

# Where the system interpreter looks for packages, relative to its prefix: for Debian's
# /usr/bin/python3, lib/python3.11/dist-packages, which is on its path for the prefix /usr/local.
find_program(EVOWALK_PYTHON python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT DEFINED EVOWALK_INSTALL_PYTHONDIR AND EVOWALK_PYTHON)
  execute_process(
    COMMAND ${EVOWALK_PYTHON} -c [[
import os, sysconfig
print(os.path.relpath(sysconfig.get_path("purelib"), sysconfig.get_path("data")))]]
    OUTPUT_VARIABLE evowalk_pythondir OUTPUT_STRIP_TRAILING_WHITESPACE
    RESULT_VARIABLE evowalk_pythondir_result)
  if(NOT evowalk_pythondir_result EQUAL 0 OR evowalk_pythondir MATCHES "^\\.\\.")
    message(FATAL_ERROR "${EVOWALK_PYTHON} names no package directory under its prefix "
                        "('${evowalk_pythondir}'): set EVOWALK_INSTALL_PYTHONDIR")
  endif()
  set(EVOWALK_INSTALL_PYTHONDIR ${evowalk_pythondir} CACHE STRING
      "Where the package evowalk_analysis is installed, relative to the prefix (or absolute)")
endif()
if(NOT EVOWALK_INSTALL_PYTHONDIR)
  message(WARNING "No /usr/bin/python3: the analysis is not installed "
                  "(set EVOWALK_INSTALL_PYTHONDIR to install it all the same)")
  return()
endif()

# Every module of analysis/ (not analysis/tests: they need the source tree and are no part of
# the package).
file(GLOB evowalk_analysis_modules CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/analysis/*.py)
install(FILES ${evowalk_analysis_modules}
        DESTINATION ${EVOWALK_INSTALL_PYTHONDIR}/evowalk_analysis)

# The analysis finds the installed binary in evowalk_analysis/_installed.py. Its path is known
# only at install time, since `cmake --install --prefix P` replaces the configured prefix.
install(CODE "
  set(evowalk_binary [[${CMAKE_INSTALL_BINDIR}/evowalk]])
  set(evowalk_module [[${EVOWALK_INSTALL_PYTHONDIR}/evowalk_analysis/_installed.py]])
  cmake_path(ABSOLUTE_PATH evowalk_binary BASE_DIRECTORY \"\${CMAKE_INSTALL_PREFIX}\" NORMALIZE)
  cmake_path(ABSOLUTE_PATH evowalk_module BASE_DIRECTORY \"\${CMAKE_INSTALL_PREFIX}\" NORMALIZE)
  string(REPLACE [[\\]] [[\\\\]] evowalk_literal \"\${evowalk_binary}\")
  string(REPLACE [[\"]] [[\\\"]] evowalk_literal \"\${evowalk_literal}\")
  message(STATUS \"Installing: \$ENV{DESTDIR}\${evowalk_module}\")
  file(WRITE \"\$ENV{DESTDIR}\${evowalk_module}\" \"EVOWALK = \\\"\${evowalk_literal}\\\"\\n\")
  list(APPEND CMAKE_INSTALL_MANIFEST_FILES \"\$ENV{DESTDIR}\${evowalk_module}\")
")
