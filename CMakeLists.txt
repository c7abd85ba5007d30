cmake_minimum_required(VERSION 3.25)
project(evowalk VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(EVOWALK_WERROR "Treat compiler warnings as errors" OFF)
option(EVOWALK_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(EVOWALK_BUILD_TESTS "Build the test executables" ON)

# Determinism: no fused multiply-add contraction, never -ffast-math.
add_compile_options(-ffp-contract=off -fno-fast-math)
if(EVOWALK_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(PkgConfig REQUIRED)
pkg_check_modules(BULLET REQUIRED IMPORTED_TARGET bullet-float64)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(MPI REQUIRED COMPONENTS CXX)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(tomlplusplus REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(fmt 9 REQUIRED)
find_path(RANDOM123_INCLUDE_DIR Random123/philox.h REQUIRED)

execute_process(COMMAND git rev-parse --short=12 HEAD
                WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}
                OUTPUT_VARIABLE EVOWALK_GIT_COMMIT OUTPUT_STRIP_TRAILING_WHITESPACE
                ERROR_QUIET)
if(NOT EVOWALK_GIT_COMMIT)
  set(EVOWALK_GIT_COMMIT "unknown")
endif()

set(EVOWALK_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wconversion)
if(EVOWALK_WERROR)
  list(APPEND EVOWALK_WARNINGS -Werror)
endif()

# The code in layers, each a library in its own directory of src/: base (genomes, random
# streams, benchmark functions), physics (the walker in Bullet, controllers, terrain, episodes),
# evolution (the algorithms and the island model), io (job files, run logs, trajectories),
# parallel (MPI transport, the evaluator) and app (the run loop, sweeps, the command line). A
# layer sees the headers of the layers below it alone, and each third-party library is private
# to the layer that uses it, so an upward include, or Bullet, HDF5 or MPI outside its layer, is
# a build error. A layer is every .cpp file of its directory, so a new file needs no line here,
# but the programs' own: src/app/main.cpp and src/app/launcher.cpp.
function(evowalk_layer name)
  file(GLOB sources CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/${name}/*.cpp)
  list(REMOVE_ITEM sources ${PROJECT_SOURCE_DIR}/src/app/main.cpp
       ${PROJECT_SOURCE_DIR}/src/app/launcher.cpp)
  add_library(evowalk_${name} STATIC ${sources})
  target_include_directories(evowalk_${name} PUBLIC src/${name})
  target_compile_options(evowalk_${name} PRIVATE ${EVOWALK_WARNINGS})
endfunction()

evowalk_layer(base)
# Eigen never threads its products, so results never depend on OpenMP threads.
target_compile_definitions(evowalk_base PUBLIC EIGEN_DONT_PARALLELIZE
  EVOWALK_VERSION="${PROJECT_VERSION}" EVOWALK_GIT_COMMIT="${EVOWALK_GIT_COMMIT}")
target_include_directories(evowalk_base SYSTEM PUBLIC ${RANDOM123_INCLUDE_DIR})
target_link_libraries(evowalk_base PUBLIC Eigen3::Eigen)

evowalk_layer(physics)
# Bullet (double precision: its define comes with the package) is the physics layer's alone.
target_link_libraries(evowalk_physics PUBLIC evowalk_base OpenMP::OpenMP_CXX
  PRIVATE PkgConfig::BULLET)

evowalk_layer(evolution)
# The search methods know genomes and measures, never the walker that makes them.
target_link_libraries(evowalk_evolution PUBLIC evowalk_base)

evowalk_layer(io)
target_link_libraries(evowalk_io PUBLIC evowalk_evolution evowalk_physics
  PRIVATE hdf5::hdf5 tomlplusplus::tomlplusplus nlohmann_json::nlohmann_json)

evowalk_layer(parallel)
target_link_libraries(evowalk_parallel PUBLIC evowalk_evolution evowalk_physics
  PRIVATE MPI::MPI_CXX)

evowalk_layer(app)
target_link_libraries(evowalk_app PUBLIC evowalk_io evowalk_parallel
  PRIVATE tomlplusplus::tomlplusplus CLI11::CLI11 nlohmann_json::nlohmann_json fmt::fmt)

# Everything, for the program, the tests and the benchmarks.
add_library(evowalk_core INTERFACE)
target_link_libraries(evowalk_core INTERFACE evowalk_app)

# The program, and the `evowalk` command that starts it with the stop signals blocked while its
# shared libraries load (src/app/launcher.cpp): static, and never instrumented by the sanitizers.
add_executable(evowalk-main src/app/main.cpp)
target_compile_options(evowalk-main PRIVATE ${EVOWALK_WARNINGS})
target_link_libraries(evowalk-main PRIVATE evowalk_core)
add_executable(evowalk src/app/launcher.cpp)
set_target_properties(evowalk PROPERTIES
  COMPILE_OPTIONS "-ffp-contract=off;${EVOWALK_WARNINGS}"
  LINK_OPTIONS "-static")
add_dependencies(evowalk evowalk-main)
# Where an installed launcher finds the program, from its own directory (cmake/install.cmake).
include(GNUInstallDirs)
file(RELATIVE_PATH evowalk_program_dir "/${CMAKE_INSTALL_BINDIR}" "/${CMAKE_INSTALL_LIBEXECDIR}/evowalk")
target_compile_definitions(evowalk PRIVATE EVOWALK_PROGRAM_DIR="${evowalk_program_dir}")

include(cmake/install.cmake)

# A peer (pagmo2, MuJoCo) that is not installed leaves its benchmark, and the tests of it, unbuilt.
# That is said loudly, naming what is not built, never in passing; and where nothing may be left
# out (CI: .ci/run sets EVOWALK_NO_SKIPS=1, having installed every package) it is an error.
function(evowalk_missing_peer)
  string(CONCAT what ${ARGN})
  if("$ENV{EVOWALK_NO_SKIPS}" STREQUAL "1")
    message(FATAL_ERROR "${what}; EVOWALK_NO_SKIPS=1 allows nothing to be left out: "
                        ".ci/install-deps all installs the peers")
  elseif(EVOWALK_BUILD_TESTS)
    message(WARNING "${what}")
  else()
    message(STATUS "${what}")
  endif()
endfunction()

# The peer check of our CMA-ES against pagmo2's (bench/peer_cmaes.cpp): built where Debian's
# libpagmo-dev is installed, a benchmark dependency only; evowalk itself never links pagmo. No
# test runs it, so a sanitizer build leaves it out, as it does the float MuJoCo peer below.
find_package(Pagmo CONFIG QUIET)
if(Pagmo_FOUND AND NOT EVOWALK_SANITIZE)
  add_executable(evowalk-peer-cmaes bench/peer_cmaes.cpp)
  target_compile_options(evowalk-peer-cmaes PRIVATE ${EVOWALK_WARNINGS})
  target_link_libraries(evowalk-peer-cmaes PRIVATE evowalk_core Pagmo::pagmo)
elseif(NOT Pagmo_FOUND)
  evowalk_missing_peer("pagmo2 not found (libpagmo-dev): evowalk-peer-cmaes, the CMA-ES peer "
                       "check against pagmo2 (docs/results.md), is not built")
endif()

# The per-core comparison of evowalk's walker with the same walker in MuJoCo
# (bench/peer_mujoco.cpp): built where Debian's libmujoco-dev is installed, a benchmark
# dependency only. It reads the walker off a Bullet world, so it links Bullet itself. Found by
# header and library: Debian 12's mujocoConfig.cmake names an include directory (libqhull_r) the
# package does not install.
find_path(MUJOCO_INCLUDE_DIR mujoco/mujoco.h)
find_library(MUJOCO_LIBRARY mujoco)
if(MUJOCO_INCLUDE_DIR AND MUJOCO_LIBRARY)
  add_executable(evowalk-peer-mujoco bench/peer_mujoco.cpp)
  target_compile_options(evowalk-peer-mujoco PRIVATE ${EVOWALK_WARNINGS})
  target_include_directories(evowalk-peer-mujoco SYSTEM PRIVATE ${MUJOCO_INCLUDE_DIR})
  target_link_libraries(evowalk-peer-mujoco PRIVATE evowalk_core ${MUJOCO_LIBRARY}
    PkgConfig::BULLET CLI11::CLI11 fmt::fmt nlohmann_json::nlohmann_json)
  # The same benchmark with the walker in Bullet's single precision, to measure what double
  # precision costs: the physics and base layers built once more against Debian's float Bullet,
  # the default walker only (no job files: the io layer links the double physics). Never part of
  # evowalk; its sources are not written for float, so their conversion warnings are off here.
  # No test runs it, so a sanitizer build leaves it out.
  pkg_check_modules(BULLET_FLOAT QUIET IMPORTED_TARGET bullet)
  if(BULLET_FLOAT_FOUND AND NOT EVOWALK_SANITIZE)
    # Every source of the two layers but bench.cpp, which needs the io layer.
    file(GLOB float_sources CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/base/*.cpp
         ${PROJECT_SOURCE_DIR}/src/physics/*.cpp)
    list(REMOVE_ITEM float_sources ${PROJECT_SOURCE_DIR}/src/physics/bench.cpp)
    add_executable(evowalk-peer-mujoco-float bench/peer_mujoco.cpp ${float_sources})
    target_compile_definitions(evowalk-peer-mujoco-float PRIVATE EVOWALK_PEER_FLOAT
      EIGEN_DONT_PARALLELIZE)
    target_compile_options(evowalk-peer-mujoco-float PRIVATE -w)
    target_include_directories(evowalk-peer-mujoco-float PRIVATE src/base src/physics)
    target_include_directories(evowalk-peer-mujoco-float SYSTEM PRIVATE ${MUJOCO_INCLUDE_DIR}
      ${RANDOM123_INCLUDE_DIR})
    target_link_libraries(evowalk-peer-mujoco-float PRIVATE ${MUJOCO_LIBRARY} PkgConfig::BULLET_FLOAT
      Eigen3::Eigen OpenMP::OpenMP_CXX CLI11::CLI11 fmt::fmt nlohmann_json::nlohmann_json)
  endif()
else()
  evowalk_missing_peer("MuJoCo not found (libmujoco-dev): evowalk-peer-mujoco, the per-core peer "
                       "benchmark, is not built, nor its tests (test_peer_mujoco, PeerMujoco.*): "
                       "CTest reports them as the one skipped test PeerMujoco.NotBuilt")
endif()

if(EVOWALK_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
  include(cmake/analysis.cmake)
  include(cmake/slurm.cmake)
  include(cmake/install_test.cmake)
endif()
