# swarmpc_dds: the distributed mode's DDS transport (Eclipse Cyclone DDS, C API) — a separate
# static library, neither installed nor exported, so the installed swarmpc package does not
# depend on Cyclone. Included from the top-level CMakeLists.txt after the tests block.
#
#   src/dds/idl/<pkg>/msg/<Type>.idl  ROS 2 types, named as rmw_cyclonedds names them
#                                     (<pkg>::msg::dds_::<Type>_)
#   src/dds/*.cc                      the bus and the message conversions (tests: *_test.cc)
#
# idlc writes <pkg>/msg/<Type>.{c,h} under ${PROJECT_BINARY_DIR}/dds_idl. This is a plain
# add_custom_command rather than Cyclone's idlc_generate(): idlc_generate puts its output in
# CMAKE_CURRENT_BINARY_DIR (here the top of the build tree) and hands the generated C to every
# target linking it as INTERFACE_SOURCES, which would compile it with our warning flags.

find_package(CycloneDDS 0.10 REQUIRED CONFIG)
find_program(SWARMPC_IDLC idlc REQUIRED DOC "Cyclone DDS IDL compiler (cyclonedds-tools)")
enable_language(C)  # the generated type support is C

set(SWARMPC_DDS_IDL_DIR ${PROJECT_SOURCE_DIR}/src/dds/idl)
set(SWARMPC_DDS_GEN_DIR ${PROJECT_BINARY_DIR}/dds_idl)
file(GLOB_RECURSE SWARMPC_DDS_IDL CONFIGURE_DEPENDS ${SWARMPC_DDS_IDL_DIR}/*.idl)
set(SWARMPC_DDS_GENERATED)
foreach(idl IN LISTS SWARMPC_DDS_IDL)
  file(RELATIVE_PATH rel ${SWARMPC_DDS_IDL_DIR} ${idl})
  string(REGEX REPLACE "\\.idl$" "" stem ${rel})
  set(outputs ${SWARMPC_DDS_GEN_DIR}/${stem}.c ${SWARMPC_DDS_GEN_DIR}/${stem}.h)
  # An IDL file includes others: regenerate when any of them changes (there are 20, all tiny).
  add_custom_command(
    OUTPUT ${outputs}
    COMMAND ${SWARMPC_IDLC} -x final -I ${SWARMPC_DDS_IDL_DIR} -b ${SWARMPC_DDS_IDL_DIR}
            -o ${SWARMPC_DDS_GEN_DIR} ${idl}
    DEPENDS ${SWARMPC_DDS_IDL}
    COMMENT "idlc ${rel}"
    VERBATIM)
  list(APPEND SWARMPC_DDS_GENERATED ${outputs})
endforeach()

# The generated type support: compiled without our warnings (it is not our code).
add_library(swarmpc_dds_types OBJECT ${SWARMPC_DDS_GENERATED})
target_include_directories(swarmpc_dds_types PUBLIC ${SWARMPC_DDS_GEN_DIR})
target_link_libraries(swarmpc_dds_types PUBLIC CycloneDDS::ddsc)
set_target_properties(swarmpc_dds_types PROPERTIES POSITION_INDEPENDENT_CODE ON)

file(GLOB SWARMPC_DDS_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/dds/*.cc)
list(FILTER SWARMPC_DDS_SOURCES EXCLUDE REGEX "_(test|benchmark)\\.cc$")
add_library(swarmpc_dds STATIC ${SWARMPC_DDS_SOURCES} $<TARGET_OBJECTS:swarmpc_dds_types>)
target_include_directories(swarmpc_dds PRIVATE ${SWARMPC_DDS_GEN_DIR}
                           ${PROJECT_SOURCE_DIR}/src/dds)
target_link_libraries(swarmpc_dds PUBLIC swarmpc PRIVATE CycloneDDS::ddsc swarmpc_warnings)
add_dependencies(swarmpc_dds swarmpc_dds_types)
set_target_properties(swarmpc_dds PROPERTIES POSITION_INDEPENDENT_CODE ON)

if(SWARMPC_BUILD_TESTS)
  file(GLOB SWARMPC_DDS_TESTS CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/dds/*_test.cc)
  if(SWARMPC_DDS_TESTS)
    add_executable(dds_test ${SWARMPC_DDS_TESTS})
    # The tests also look at the wire (src/dds/wire.h, the generated types, raw ddsc readers).
    target_include_directories(dds_test PRIVATE ${SWARMPC_DDS_GEN_DIR}
                               ${PROJECT_SOURCE_DIR}/src/dds)
    target_link_libraries(dds_test PRIVATE swarmpc_dds CycloneDDS::ddsc GTest::gtest_main
                          swarmpc_warnings)
    add_dependencies(dds_test swarmpc_dds_types)
    gtest_discover_tests(dds_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
  endif()
endif()
