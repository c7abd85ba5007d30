# What `cmake --install` puts under the prefix: the binary in bin/, the shipped jobs in
# share/evowalk/jobs, the analysis as the package evowalk_analysis of the system interpreter, and
# the user documentation in share/doc/evowalk. tests/install checks every file of it.

include(GNUInstallDirs)

install(TARGETS evowalk RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# The launcher finds the program in ../libexec/evowalk (src/app/launcher.cpp).
install(TARGETS evowalk-main RUNTIME DESTINATION ${CMAKE_INSTALL_LIBEXECDIR}/evowalk)

set(EVOWALK_INSTALL_JOBSDIR ${CMAKE_INSTALL_DATADIR}/evowalk/jobs)
install(FILES
  jobs/README.md
  jobs/cmaes_sphere.toml
  jobs/defaults.toml
  jobs/islands_study.toml
  jobs/map_elites.toml
  jobs/mutation_population.toml
  jobs/quickstart.toml
  jobs/seed.toml
  jobs/sine.toml
  jobs/tiny_sweep.toml
  jobs/topology_study.toml
  DESTINATION ${EVOWALK_INSTALL_JOBSDIR})
install(FILES jobs/slurm/README.md DESTINATION ${EVOWALK_INSTALL_JOBSDIR}/slurm)
install(PROGRAMS
  jobs/slurm/run.sbatch
  jobs/slurm/sweep-array.sbatch
  DESTINATION ${EVOWALK_INSTALL_JOBSDIR}/slurm)
install(PROGRAMS
  jobs/studies/cmaes_study.sh
  jobs/studies/fault_campaign.py
  jobs/studies/ipop_study.sh
  jobs/studies/islands_study.sh
  jobs/studies/map_elites_study.sh
  jobs/studies/memory_study.sh
  jobs/studies/mujoco_peer.py
  jobs/studies/mutation_population.py
  jobs/studies/runner_costs.py
  jobs/studies/scaling.sh
  jobs/studies/seed_study.sh
  jobs/studies/sweep_balance.sh
  jobs/studies/task_study.sh
  jobs/studies/writer_overlap.sh
  DESTINATION ${EVOWALK_INSTALL_JOBSDIR}/studies)
install(FILES jobs/studies/common.sh DESTINATION ${EVOWALK_INSTALL_JOBSDIR}/studies)
install(FILES
  jobs/tasks/efficient.toml
  jobs/tasks/flat_speed.toml
  jobs/tasks/push_recovery.toml
  jobs/tasks/rough_speed.toml
  DESTINATION ${EVOWALK_INSTALL_JOBSDIR}/tasks)

# jobs/README.md goes to jobs/ and the docs/ pages to docs/ beside README.md, where the links
# between them point.
install(FILES README.md DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(FILES jobs/README.md DESTINATION ${CMAKE_INSTALL_DOCDIR}/jobs)
install(FILES
  docs/design.md
  docs/guide.md
  docs/results.md
  DESTINATION ${CMAKE_INSTALL_DOCDIR}/docs)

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

# Not analysis/tests: they need the source tree and are no part of the package.
install(FILES
  analysis/__init__.py
  analysis/__main__.py
  analysis/animate.py
  analysis/archive.py
  analysis/cli.py
  analysis/compare.py
  analysis/dependencies.py
  analysis/errors.py
  analysis/load.py
  analysis/lock.py
  analysis/plot.py
  analysis/report.py
  analysis/significance.py
  analysis/stats.py
  analysis/sweep.py
  analysis/watch.py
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
