find_package(GTest REQUIRED)
include(GoogleTest)

# One test executable per module; each test case is its own CTest test.
function(evowalk_test name)
  add_executable(${name} ${name}.cpp)
  target_compile_options(${name} PRIVATE ${EVOWALK_WARNINGS})
  target_link_libraries(${name} PRIVATE evowalk_core GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    EVOWALK_BINARY="$<TARGET_FILE:evowalk>"
    EVOWALK_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(${name} evowalk)
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 60
                       PROPERTIES TIMEOUT 600)
endfunction()

evowalk_test(test_genome)
evowalk_test(test_job)
evowalk_test(test_walker)
evowalk_test(test_controller)
evowalk_test(test_episode)
evowalk_test(test_terrain)
evowalk_test(test_cli)
evowalk_test(test_ga)
evowalk_test(test_cmaes)
evowalk_test(test_algorithm)
evowalk_test(test_map_elites)
evowalk_test(test_runlog)
evowalk_test(test_run)
evowalk_test(test_island)
evowalk_test(test_sweep)
evowalk_test(test_lock)
evowalk_test(test_faults)
evowalk_test(test_reference)

# The end-to-end tests read the HDF5 files the binary writes.
find_package(HDF5 REQUIRED COMPONENTS C)
target_link_libraries(test_cli PRIVATE hdf5::hdf5)
target_link_libraries(test_runlog PRIVATE hdf5::hdf5)
target_link_libraries(test_run PRIVATE hdf5::hdf5)
target_link_libraries(test_sweep PRIVATE hdf5::hdf5)
target_link_libraries(test_faults PRIVATE hdf5::hdf5)
target_link_libraries(test_reference PRIVATE hdf5::hdf5)
# The MPI tests launch the binary with the mpiexec that belongs to the MPI evowalk links.
target_compile_definitions(test_run PRIVATE EVOWALK_MPIEXEC="${MPIEXEC_EXECUTABLE}")
target_compile_definitions(test_sweep PRIVATE EVOWALK_MPIEXEC="${MPIEXEC_EXECUTABLE}")
target_compile_definitions(test_faults PRIVATE EVOWALK_MPIEXEC="${MPIEXEC_EXECUTABLE}")
target_compile_definitions(test_reference PRIVATE EVOWALK_MPIEXEC="${MPIEXEC_EXECUTABLE}")
target_link_libraries(test_walker PRIVATE PkgConfig::BULLET)
