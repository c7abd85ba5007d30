find_package(GTest REQUIRED)
include(GoogleTest)

# One test executable per module; each test case is its own CTest test. A case that calls
# GTEST_SKIP is reported by CTest as skipped, not passed: gtest_discover_tests (CMake 3.25)
# gives every case SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]", GoogleTest's line for a skip.
# Further arguments are more test properties (LABELS hosts).
function(evowalk_test name)
  add_executable(${name} ${name}.cpp)
  target_compile_options(${name} PRIVATE ${EVOWALK_WARNINGS})
  target_link_libraries(${name} PRIVATE evowalk_core GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    EVOWALK_BINARY="$<TARGET_FILE:evowalk>"
    EVOWALK_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(${name} evowalk)
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 60
                       PROPERTIES TIMEOUT 600 ${ARGN})
endfunction()

evowalk_test(test_genome)
evowalk_test(test_job)
evowalk_test(test_walker)
evowalk_test(test_controller)
evowalk_test(test_episode)
evowalk_test(test_problem)
evowalk_test(test_terrain)
evowalk_test(test_ground_contact)
evowalk_test(test_cli)
evowalk_test(test_ga)
evowalk_test(test_cmaes)
evowalk_test(test_algorithm)
evowalk_test(test_map_elites)
evowalk_test(test_cma_me)
evowalk_test(test_runlog)
evowalk_test(test_run)
evowalk_test(test_island)
evowalk_test(test_names)
evowalk_test(test_sweep)
evowalk_test(test_evaluator)
evowalk_test(test_lock)
evowalk_test(test_faults)
evowalk_test(test_reference)
evowalk_test(test_memory)
evowalk_test(test_json)
evowalk_test(test_trial_and_error)
evowalk_test(test_adapt)

# The end-to-end tests read the HDF5 files the binary writes.
find_package(HDF5 REQUIRED COMPONENTS C)
target_link_libraries(test_cli PRIVATE hdf5::hdf5)
target_link_libraries(test_runlog PRIVATE hdf5::hdf5)
target_link_libraries(test_run PRIVATE hdf5::hdf5)
target_link_libraries(test_sweep PRIVATE hdf5::hdf5)
target_link_libraries(test_faults PRIVATE hdf5::hdf5)
target_link_libraries(test_reference PRIVATE hdf5::hdf5)
target_link_libraries(test_adapt PRIVATE hdf5::hdf5 nlohmann_json::nlohmann_json)
# The MPI tests launch the binary with the mpiexec that belongs to the MPI evowalk links.
target_compile_definitions(test_run PRIVATE EVOWALK_MPIEXEC="${MPIEXEC_EXECUTABLE}")
target_compile_definitions(test_sweep PRIVATE EVOWALK_MPIEXEC="${MPIEXEC_EXECUTABLE}")
target_compile_definitions(test_faults PRIVATE EVOWALK_MPIEXEC="${MPIEXEC_EXECUTABLE}")
target_compile_definitions(test_reference PRIVATE EVOWALK_MPIEXEC="${MPIEXEC_EXECUTABLE}")
# Two hosts on this machine (network namespaces): `ctest -L hosts`. Not in sanitizer builds, as
# the Slurm tests are not: they test the launch across hosts, whose evowalk code the one-host MPI
# tests run under the sanitizers.
if(NOT EVOWALK_SANITIZE)
  evowalk_test(test_hosts LABELS hosts)
  target_link_libraries(test_hosts PRIVATE hdf5::hdf5)
endif()
target_link_libraries(test_walker PRIVATE PkgConfig::BULLET)
target_link_libraries(test_ground_contact PRIVATE PkgConfig::BULLET)

# The walls between the layers (CMakeLists.txt): each case is a source that sees what one layer
# sees and includes what that layer must not; building it must fail for want of the header. The
# first case must build, so that a failure of the others means the wall and not a broken check.
function(layer_wall name header must_fail)
  set(source ${CMAKE_CURRENT_BINARY_DIR}/wall_${name}.cpp)
  file(WRITE ${source} "#include <${header}>\n")
  add_library(wall_${name} OBJECT EXCLUDE_FROM_ALL ${source})
  target_link_libraries(wall_${name} PRIVATE ${ARGN})
  add_test(NAME layers.${name}
           COMMAND ${CMAKE_COMMAND} --build ${CMAKE_BINARY_DIR} --target wall_${name})
  set_tests_properties(layers.${name} PROPERTIES LABELS layers RESOURCE_LOCK build_tree)
  if(must_fail)
    set_tests_properties(layers.${name} PROPERTIES
                         PASS_REGULAR_EXPRESSION "${header}: No such file or directory")
  endif()
endfunction()
layer_wall(physics_sees_base_and_bullet genome.hpp FALSE evowalk_physics PkgConfig::BULLET)
layer_wall(physics_does_not_see_evolution ga.hpp TRUE evowalk_physics PkgConfig::BULLET)
layer_wall(evolution_does_not_see_bullet btBulletDynamicsCommon.h TRUE evowalk_evolution)
layer_wall(evolution_does_not_see_io runlog.hpp TRUE evowalk_evolution)
layer_wall(evolution_does_not_see_physics episode.hpp TRUE evowalk_evolution)
layer_wall(io_does_not_see_parallel transport.hpp TRUE evowalk_io)
layer_wall(parallel_does_not_see_hdf5 hdf5.h TRUE evowalk_parallel)
layer_wall(app_does_not_see_mpi mpi.h TRUE evowalk_app)
# JSON is presentation, the app layer's: no file of src/physics includes nlohmann or mentions
# JSON. nlohmann's header sits in a system directory, so this is read off the sources, not built;
# the check itself must catch src/app, which writes JSON.
function(no_json_wall name dir must_fail)
  add_test(NAME layers.${name}
           COMMAND ${CMAKE_COMMAND} -DDIR=${dir} -P ${CMAKE_CURRENT_SOURCE_DIR}/no_json.cmake)
  set_tests_properties(layers.${name} PROPERTIES LABELS layers WILL_FAIL ${must_fail})
endfunction()
no_json_wall(json_check_catches_app ${PROJECT_SOURCE_DIR}/src/app TRUE)
no_json_wall(physics_knows_no_json ${PROJECT_SOURCE_DIR}/src/physics FALSE)
target_link_libraries(test_sweep PRIVATE nlohmann_json::nlohmann_json)
target_link_libraries(test_memory PRIVATE nlohmann_json::nlohmann_json)
target_link_libraries(test_json PRIVATE nlohmann_json::nlohmann_json)

# The per-core peer benchmark against MuJoCo, where it is built (libmujoco-dev installed).
if(TARGET evowalk-peer-mujoco)
  evowalk_test(test_peer_mujoco)
  target_compile_definitions(test_peer_mujoco PRIVATE
    EVOWALK_PEER_MUJOCO="$<TARGET_FILE:evowalk-peer-mujoco>")
  target_include_directories(test_peer_mujoco SYSTEM PRIVATE ${MUJOCO_INCLUDE_DIR})
  target_link_libraries(test_peer_mujoco PRIVATE nlohmann_json::nlohmann_json ${MUJOCO_LIBRARY}
    PkgConfig::BULLET)
  add_dependencies(test_peer_mujoco evowalk-peer-mujoco)
else()
  # Not built without MuJoCo (see the warning at configure time): a placeholder in their stead,
  # reported as skipped, so that they do not vanish from the results.
  add_test(NAME PeerMujoco.NotBuilt
           COMMAND sh -c "echo 'test_peer_mujoco is not built: MuJoCo (libmujoco-dev) was not found at configure time'; exit 77")
  set_tests_properties(PeerMujoco.NotBuilt PROPERTIES SKIP_RETURN_CODE 77)
endif()
