# The report area's build: cairo for the figures, and the web replay (three.js + web/src)
# bundled once by esbuild at build time and embedded in the library, so the installed tool needs
# neither Node nor a network at run time. Node and web/node_modules come from
# scripts/install-deps.sh (`npm ci` in web/); nothing is downloaded here.
# Included from the top-level CMakeLists.txt after the swarmpc target exists.

pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo fontconfig)
target_link_libraries(swarmpc PRIVATE PkgConfig::CAIRO)

set(SWARMPC_WEB_DIR ${PROJECT_SOURCE_DIR}/web)
find_program(SWARMPC_NODE NAMES node nodejs)
if(NOT SWARMPC_NODE)
  message(FATAL_ERROR
    "swarmpc: Node.js (node) not found. It is needed at build time to bundle the report page "
    "(web/). Install it with scripts/install-deps.sh (Debian packages nodejs and npm), or pass "
    "-DSWARMPC_NODE=/path/to/node.")
endif()
if(NOT EXISTS ${SWARMPC_WEB_DIR}/node_modules/esbuild/package.json OR
   NOT EXISTS ${SWARMPC_WEB_DIR}/node_modules/three/package.json)
  message(FATAL_ERROR
    "swarmpc: ${SWARMPC_WEB_DIR}/node_modules is missing or incomplete. Run "
    "scripts/install-deps.sh (or `npm ci` in web/) once; the build itself never downloads.")
endif()

file(GLOB SWARMPC_WEB_SOURCES CONFIGURE_DEPENDS ${SWARMPC_WEB_DIR}/src/*)
set(SWARMPC_REPORT_ASSETS ${PROJECT_BINARY_DIR}/generated/report_assets.cc)
add_custom_command(
  OUTPUT ${SWARMPC_REPORT_ASSETS} ${PROJECT_BINARY_DIR}/generated/report.js
  COMMAND ${SWARMPC_NODE} ${SWARMPC_WEB_DIR}/build.mjs ${SWARMPC_REPORT_ASSETS}
          ${PROJECT_BINARY_DIR}/generated/report.js
  DEPENDS ${SWARMPC_WEB_SOURCES} ${SWARMPC_WEB_DIR}/build.mjs
          ${SWARMPC_WEB_DIR}/package-lock.json
  WORKING_DIRECTORY ${SWARMPC_WEB_DIR}
  COMMENT "Bundling the report page (esbuild) and embedding it"
  VERBATIM)
target_sources(swarmpc PRIVATE ${SWARMPC_REPORT_ASSETS})

# Frame-rate floor of the 32-drone browser test. 0 (default): the test measures and prints the
# frame rate but does not judge it. Rendering is software GL (SwiftShader) on a shared 2-core VM
# whose throughput varies with the host: the same page measured 60 fps in one hour and 17 fps in
# another with the machine otherwise idle, so a timed assertion would fail CI at random. The
# frame rate is a benchmark figure instead (docs/benchmarks.md, "Report"; the command there
# passes --min-fps 30). Set it (e.g. -DSWARMPC_REPORT_MIN_FPS=30) to enforce a floor.
set(SWARMPC_REPORT_MIN_FPS 0 CACHE STRING "Minimum playback fps of the 32-drone report test (0: measure only)")

if(SWARMPC_BUILD_TESTS AND SWARMPC_BUILD_TOOL_TESTS)
  # A synthetic run of many drones (no flight): for the size and frame-rate checks.
  add_executable(report_synthetic_run ${PROJECT_SOURCE_DIR}/tests/report/synthetic_run.cc)
  target_link_libraries(report_synthetic_run PRIVATE swarmpc swarmpc_warnings)

  set(report_artifacts ${PROJECT_BINARY_DIR}/test-artifacts/report)
  # Fixtures: a real (short) flight, and the synthetic 32-drone 60 s run.
  add_test(NAME report.fixture.flight
           COMMAND $<TARGET_FILE:swarmpc_cli> run hexagon-expand --quiet --force --set duration=4
                   --out ${report_artifacts}/hexagon-expand)
  set_tests_properties(report.fixture.flight PROPERTIES FIXTURES_SETUP report_flight
                       TIMEOUT 300)
  add_test(NAME report.fixture.swarm32
           COMMAND report_synthetic_run ${report_artifacts}/swarm32 32 60 --html-only)
  set_tests_properties(report.fixture.swarm32 PROPERTIES FIXTURES_SETUP report_swarm32
                       TIMEOUT 300)
  # `swarmpc report DIR` regenerates the report of a finished run.
  add_test(NAME report.regenerate
           COMMAND $<TARGET_FILE:swarmpc_cli> report ${report_artifacts}/hexagon-expand)
  set_tests_properties(report.regenerate PROPERTIES FIXTURES_REQUIRED report_flight
                       FIXTURES_SETUP report_regenerated TIMEOUT 120
                       PASS_REGULAR_EXPRESSION "report.html")
  add_test(NAME report.bad_dir COMMAND $<TARGET_FILE:swarmpc_cli> report ${report_artifacts}/none)
  set_tests_properties(report.bad_dir PROPERTIES PASS_REGULAR_EXPRESSION "not a directory")
  # The page in headless Chromium (networking off) and the MCAP log read back by @mcap/core.
  find_program(SWARMPC_CHROMIUM NAMES chromium chromium-browser)
  if(SWARMPC_CHROMIUM)
    add_test(NAME report.browser
             COMMAND ${SWARMPC_NODE} ${SWARMPC_WEB_DIR}/test/report_browser_test.mjs
                     --chromium ${SWARMPC_CHROMIUM}
                     --report ${report_artifacts}/hexagon-expand/report.html --drones 6
                     --screenshot ${report_artifacts}/hexagon-expand.png)
    set_tests_properties(report.browser PROPERTIES FIXTURES_REQUIRED report_regenerated
                         TIMEOUT 120 RUN_SERIAL ON)
    add_test(NAME report.browser_swarm32
             COMMAND ${SWARMPC_NODE} ${SWARMPC_WEB_DIR}/test/report_browser_test.mjs
                     --chromium ${SWARMPC_CHROMIUM}
                     --report ${report_artifacts}/swarm32/report.html --drones 32
                     --max-bytes 5000000 --min-fps ${SWARMPC_REPORT_MIN_FPS}
                     --screenshot ${report_artifacts}/swarm32.png)
    set_tests_properties(report.browser_swarm32 PROPERTIES FIXTURES_REQUIRED report_swarm32
                         TIMEOUT 120 RUN_SERIAL ON)
  else()
    message(WARNING "swarmpc: chromium not found: the report browser tests are not registered "
                    "(scripts/install-deps.sh installs it)")
  endif()
  add_test(NAME report.mcap_roundtrip
           COMMAND ${SWARMPC_NODE} ${SWARMPC_WEB_DIR}/test/mcap_roundtrip_test.mjs
                   ${report_artifacts}/hexagon-expand/run.mcap --agents 6)
  set_tests_properties(report.mcap_roundtrip PROPERTIES FIXTURES_REQUIRED report_regenerated
                       TIMEOUT 60)
endif()
