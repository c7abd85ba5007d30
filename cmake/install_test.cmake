# The install test (tests/install/test_install.sh): `cmake --install` of this build into a new
# directory, then the installed binary, jobs and analysis used from elsewhere, as a user would.
#
# Not registered in sanitizer builds: an instrumented binary says nothing more about the install.
# Nor where a directory of the layout is absolute: the install would then leave the temporary
# prefix and write to the system.

if(EVOWALK_SANITIZE)
  return()
endif()
foreach(dir CMAKE_INSTALL_BINDIR CMAKE_INSTALL_LIBEXECDIR EVOWALK_INSTALL_JOBSDIR
            CMAKE_INSTALL_DOCDIR EVOWALK_INSTALL_PYTHONDIR)
  if(IS_ABSOLUTE "${${dir}}" OR NOT ${dir})
    message(WARNING "The install test is not registered: ${dir} is '${${dir}}', not relative")
    return()
  endif()
endforeach()

add_test(NAME install
  COMMAND bash ${PROJECT_SOURCE_DIR}/tests/install/test_install.sh
          ${CMAKE_COMMAND} ${CMAKE_BINARY_DIR} $<TARGET_FILE:evowalk> ${PROJECT_SOURCE_DIR}
          ${EVOWALK_PYTHON} ${CMAKE_INSTALL_BINDIR} ${EVOWALK_INSTALL_JOBSDIR}
          ${CMAKE_INSTALL_DOCDIR} ${EVOWALK_INSTALL_PYTHONDIR} ${CMAKE_INSTALL_LIBEXECDIR})
set_tests_properties(install PROPERTIES
  LABELS install
  # About 3 s here; each step of the script has its own, shorter timeout.
  TIMEOUT 300)
