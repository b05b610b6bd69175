cmake_minimum_required(VERSION 3.20)
project(swarmpc VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(SWARMPC_BUILD_TESTS "Build the GoogleTest suite" ON)
option(SWARMPC_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
option(SWARMPC_BUILD_EXAMPLES "Build the examples" ON)
option(SWARMPC_WERROR "Treat warnings as errors" OFF)
option(SWARMPC_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(SWARMPC_PRECOMPILE_HEADERS
       "Precompile Eigen, GoogleTest and the standard headers most sources include" ON)
# The sanitizer build of CI turns this off: the library's, DDS and distributed tests run there,
# the tool's end-to-end tests (subprocesses of the same library code) in the Release suite.
option(SWARMPC_BUILD_TOOL_TESTS
       "Build the command-line tool and its end-to-end, report and benchmark-harness tests" ON)

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(Threads REQUIRED)
find_package(TBB REQUIRED)          # the decentralised controllers' thread pool
find_package(PkgConfig REQUIRED)
# Debian's IPOPT 3.11 ships only a pkg-config file (headers under coin/).
pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt)

add_library(swarmpc_warnings INTERFACE)
target_compile_options(swarmpc_warnings INTERFACE -Wall -Wextra -Wpedantic
                       $<$<BOOL:${SWARMPC_WERROR}>:-Werror>)
if(SWARMPC_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

# --- library ------------------------------------------------------------------------------------
# Sources follow the data flow: one folder per area, tests (*_test.cc) beside the code.
set(SWARMPC_AREAS common geometry planning orca risk dynamics qp nlp control sim scenario io report)
set(SWARMPC_SOURCES)
foreach(area IN LISTS SWARMPC_AREAS)
  file(GLOB area_sources CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/${area}/*.cc)
  list(FILTER area_sources EXCLUDE REGEX "_(test|benchmark)\\.cc$")
  list(APPEND SWARMPC_SOURCES ${area_sources})
endforeach()

add_library(swarmpc ${SWARMPC_SOURCES})
# The structured QP solver's small dense kernels: let GCC reassociate the dot products so it
# can vectorise them, and fuse multiply-adds (ISO C++ mode turns contraction off; the AVX2
# kernels need it to emit FMAs). No -ffinite-math-only: the solver tests for inf/NaN. The
# kernels are headers included by riccati_qp_solver.cc only; the solver's other sources get the
# same flags so that no part of the solver is compiled with different floating-point rules.
set_source_files_properties(src/qp/riccati_qp_solver.cc
                            src/qp/riccati_flops.cc PROPERTIES
  COMPILE_OPTIONS "-fassociative-math;-fno-signed-zeros;-fno-trapping-math;-ffp-contract=fast")
add_library(swarmpc::swarmpc ALIAS swarmpc)
target_include_directories(swarmpc PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(swarmpc
  PUBLIC Eigen3::Eigen Threads::Threads
  PRIVATE yaml-cpp nlohmann_json::nlohmann_json PkgConfig::IPOPT TBB::tbb
          $<BUILD_INTERFACE:swarmpc_warnings>)
target_compile_definitions(swarmpc PRIVATE SWARMPC_VERSION="${PROJECT_VERSION}")
set_target_properties(swarmpc PROPERTIES POSITION_INDEPENDENT_CODE ON)
# Built-in scenarios: scenarios/*.yaml compiled into the library (the installed tool needs no
# data files).
list(APPEND CMAKE_MODULE_PATH ${PROJECT_SOURCE_DIR}/cmake)
include(EmbedScenarios)
swarmpc_embed_scenarios(swarmpc ${PROJECT_SOURCE_DIR}/scenarios)

# --- command-line tool -----------------------------------------------------------------------------
file(GLOB SWARMPC_APP_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/apps/*.cc)
list(FILTER SWARMPC_APP_SOURCES EXCLUDE REGEX "_test\\.cc$")
add_executable(swarmpc_cli ${SWARMPC_APP_SOURCES})
set_target_properties(swarmpc_cli PROPERTIES OUTPUT_NAME swarmpc
                      RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
target_link_libraries(swarmpc_cli PRIVATE swarmpc CLI11::CLI11 nlohmann_json::nlohmann_json
                      swarmpc_warnings)
target_compile_definitions(swarmpc_cli PRIVATE SWARMPC_VERSION="${PROJECT_VERSION}")

# --- tests -------------------------------------------------------------------------------------------
if(SWARMPC_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  foreach(area IN LISTS SWARMPC_AREAS)
    file(GLOB area_tests CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/${area}/*_test.cc)
    if(area_tests)
      add_executable(${area}_test ${area_tests})
      target_link_libraries(${area}_test PRIVATE swarmpc GTest::gtest_main yaml-cpp
                            nlohmann_json::nlohmann_json PkgConfig::IPOPT swarmpc_warnings)
      target_compile_definitions(${area}_test PRIVATE
        SWARMPC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
      gtest_discover_tests(${area}_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
    endif()
  endforeach()
  # End-to-end tests of the command-line tool (exit codes, outputs).
  file(GLOB cli_tests CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/apps/*_test.cc)
  if(cli_tests AND SWARMPC_BUILD_TOOL_TESTS)
    add_executable(cli_test ${cli_tests})
    target_link_libraries(cli_test PRIVATE GTest::gtest_main nlohmann_json::nlohmann_json
                          swarmpc_warnings)
    target_compile_definitions(cli_test PRIVATE
      SWARMPC_BINARY="$<TARGET_FILE:swarmpc_cli>"
      SWARMPC_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
      $<$<BOOL:${SWARMPC_SANITIZE}>:SWARMPC_SANITIZED_BUILD>)
    add_dependencies(cli_test swarmpc_cli)
    # Real-time runs (suites named RealTime*) race the wall clock with several processes, so
    # they run alone: a parallel test on 2 cores would steal the agents' deadlines.
    gtest_discover_tests(cli_test DISCOVERY_TIMEOUT 60 TEST_FILTER "-RealTime*"
                         PROPERTIES TIMEOUT 600)
    gtest_discover_tests(cli_test DISCOVERY_TIMEOUT 60 TEST_FILTER "RealTime*"
                         PROPERTIES TIMEOUT 600 RUN_SERIAL TRUE)
  endif()
  # The installed package works for a consumer (skipped under sanitizers: the consumer would
  # need the sanitizer runtime flags too).
  if(NOT SWARMPC_SANITIZE)
    add_test(NAME install.find_package_consumer
             COMMAND ${PROJECT_SOURCE_DIR}/tests/install_consumer_test.sh
                     ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
    set_tests_properties(install.find_package_consumer PROPERTIES TIMEOUT 600)
  endif()
endif()
include(SwarmpcDds)  # swarmpc_dds (Cyclone DDS transport, not installed) and dds_test
# The distributed mode (simulator, agent, launch: src/distributed/) on top of swarmpc_dds; only
# the command-line tool links it.
file(GLOB SWARMPC_DISTRIBUTED_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/distributed/*.cc)
list(FILTER SWARMPC_DISTRIBUTED_SOURCES EXCLUDE REGEX "_test\\.cc$")
add_library(swarmpc_distributed STATIC ${SWARMPC_DISTRIBUTED_SOURCES})
target_link_libraries(swarmpc_distributed PUBLIC swarmpc swarmpc_dds PRIVATE swarmpc_warnings)
target_link_libraries(swarmpc_cli PRIVATE swarmpc_distributed)
if(SWARMPC_BUILD_TESTS)
  file(GLOB SWARMPC_DISTRIBUTED_TESTS CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/distributed/*_test.cc)
  if(SWARMPC_DISTRIBUTED_TESTS)
    add_executable(distributed_test ${SWARMPC_DISTRIBUTED_TESTS})
    target_link_libraries(distributed_test PRIVATE swarmpc_distributed GTest::gtest_main
                          swarmpc_warnings)
    gtest_discover_tests(distributed_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
  endif()
endif()

include(SwarmpcReport)  # report.html bundle, figures (cairo), report tests

# --- benchmark harnesses ---------------------------------------------------------------------------
# The closed-loop QP and ORCA-MPC benchmark harnesses (src/benchmarks/): the top library layer,
# linked only by the command-line tool (`swarmpc bench`), the Google Benchmark programs and
# their own tests; not installed.
file(GLOB SWARMPC_HARNESS_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/benchmarks/*.cc)
list(FILTER SWARMPC_HARNESS_SOURCES EXCLUDE REGEX "_test\\.cc$")
add_library(swarmpc_harness STATIC ${SWARMPC_HARNESS_SOURCES})
target_link_libraries(swarmpc_harness PUBLIC swarmpc
                      PRIVATE nlohmann_json::nlohmann_json swarmpc_warnings)
target_link_libraries(swarmpc_cli PRIVATE swarmpc_harness)
if(NOT SWARMPC_BUILD_TOOL_TESTS)  # built on request only (`--target swarmpc_cli`)
  set_target_properties(swarmpc_cli swarmpc_harness PROPERTIES EXCLUDE_FROM_ALL ON)
endif()
if(SWARMPC_BUILD_TESTS AND SWARMPC_BUILD_TOOL_TESTS)
  file(GLOB SWARMPC_HARNESS_TESTS CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/benchmarks/*_test.cc)
  add_executable(benchmarks_test ${SWARMPC_HARNESS_TESTS})
  target_link_libraries(benchmarks_test PRIVATE swarmpc_harness GTest::gtest_main yaml-cpp
                        nlohmann_json::nlohmann_json PkgConfig::IPOPT swarmpc_warnings)
  target_compile_definitions(benchmarks_test PRIVATE SWARMPC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(benchmarks_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endif()

# --- benchmarks and examples ---------------------------------------------------------------------------
if(SWARMPC_BUILD_BENCHMARKS)
  find_package(benchmark QUIET)
  file(GLOB bench_sources CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/bench/*.cc)
  if(benchmark_FOUND AND bench_sources)
    add_executable(swarmpc_benchmarks ${bench_sources})
    target_link_libraries(swarmpc_benchmarks PRIVATE swarmpc swarmpc_harness
                          benchmark::benchmark_main swarmpc_warnings)
  endif()
endif()
if(SWARMPC_BUILD_EXAMPLES)
  file(GLOB example_sources CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/examples/*.cc)
  foreach(example IN LISTS example_sources)
    get_filename_component(name ${example} NAME_WE)
    add_executable(example_${name} ${example})
    target_link_libraries(example_${name} PRIVATE swarmpc swarmpc_warnings)
    if(SWARMPC_BUILD_TESTS)
      add_test(NAME example.${name} COMMAND example_${name})
    endif()
  endforeach()
endif()

# --- precompiled headers ---------------------------------------------------------------------------
# Eigen/Core, GoogleTest and nlohmann/json take 2-4 s each to parse per source file (measured
# under the sanitizers); parsed once per target instead, ten library sources compiled 20 %
# faster (156 s against 195 s, same flags). Only headers whose meaning no source changes with a
# macro. With ccache, set CCACHE_SLOPPINESS=pch_defines,time_macros to keep its hits. The
# structured QP solver's sources have their own floating-point flags (above) and keep plain
# includes.
if(SWARMPC_PRECOMPILE_HEADERS)
  set(SWARMPC_PCH_STD <algorithm> <cmath> <cstdint> <functional> <limits> <memory> <optional>
      <span> <stdexcept> <string> <utility> <vector>)
  set(SWARMPC_PCH <Eigen/Core> <Eigen/Geometry> ${SWARMPC_PCH_STD})
  set_source_files_properties(src/qp/riccati_qp_solver.cc src/qp/riccati_flops.cc
                              PROPERTIES SKIP_PRECOMPILE_HEADERS ON)
  target_precompile_headers(swarmpc PRIVATE ${SWARMPC_PCH})
  foreach(target swarmpc_harness swarmpc_distributed)  # other flags (no -fPIC): their own
    target_precompile_headers(${target} PRIVATE ${SWARMPC_PCH})
  endforeach()
  target_precompile_headers(swarmpc_cli PRIVATE ${SWARMPC_PCH} <nlohmann/json.hpp> <CLI/CLI.hpp>)
  if(SWARMPC_BUILD_TESTS)
    # The area tests share their flags: one header for all of them.
    set(first_test "")
    foreach(area IN LISTS SWARMPC_AREAS)
      if(NOT TARGET ${area}_test)
        continue()
      endif()
      if(first_test STREQUAL "")
        set(first_test ${area}_test)
        target_precompile_headers(${first_test} PRIVATE ${SWARMPC_PCH} <gtest/gtest.h>)
      else()
        target_precompile_headers(${area}_test REUSE_FROM ${first_test})
      endif()
    endforeach()
    foreach(target benchmarks_test distributed_test dds_test)
      if(TARGET ${target})
        target_precompile_headers(${target} PRIVATE ${SWARMPC_PCH} <gtest/gtest.h>)
      endif()
    endforeach()
    if(TARGET cli_test)  # runs the binary: no Eigen
      target_precompile_headers(cli_test PRIVATE ${SWARMPC_PCH_STD} <gtest/gtest.h>
                                <nlohmann/json.hpp>)
    endif()
  endif()
endif()

# --- install and package config -------------------------------------------------------------------------
install(TARGETS swarmpc EXPORT swarmpcTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(TARGETS swarmpc_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY include/swarmpc DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY scenarios/ DESTINATION ${CMAKE_INSTALL_DATADIR}/swarmpc/scenarios)
install(EXPORT swarmpcTargets NAMESPACE swarmpc::
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/swarmpc)
configure_package_config_file(cmake/swarmpcConfig.cmake.in
  ${PROJECT_BINARY_DIR}/swarmpcConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/swarmpc)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/swarmpcConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/swarmpcConfig.cmake
        ${PROJECT_BINARY_DIR}/swarmpcConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/swarmpc)
