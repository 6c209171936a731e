# CLI tests: GoogleTest executables that run the built `voxcam` binary (label e2e or unit).
file(GLOB tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
foreach(src IN LISTS tests)
  get_filename_component(name ${src} NAME_WE)
  set(target test_tools_${name})
  add_executable(${target} ${src})
  # planner: its generated test parts (planner/test_parts.h).
  target_link_libraries(${target} PRIVATE voxcam::core voxcam::planner voxcam_warnings voxcam_test_support
                        GTest::gtest GTest::gtest_main nlohmann_json::nlohmann_json)
  # VOXCAM_CLI_MODULES: whether the CLI loads render/ and imgcodecs as modules (tools/CMakeLists.txt).
  if(VOXCAM_CLI_MODULES)
    set(cli_modules 1)
  else()
    set(cli_modules 0)
  endif()
  target_compile_definitions(${target} PRIVATE VOXCAM_EXE="$<TARGET_FILE:voxcam>"
    VOXCAM_TEST_DATA="${VOXCAM_TEST_DATA}" VOXCAM_CORPUS="${VOXCAM_CORPUS}"
    VOXCAM_CLI_MODULES=${cli_modules})
  add_dependencies(${target} voxcam)
  set(label unit)
  if(name MATCHES "_e2e_test$")
    set(label e2e)
  endif()
  set(extra_properties)
  if(name MATCHES "slurm")
    # One Slurm test at a time on the tools/slurm-local cluster, stopped after the last one.
    set(extra_properties FIXTURES_REQUIRED slurm_local RESOURCE_LOCK slurm_local)
  endif()
  gtest_discover_tests(${target} PROPERTIES LABELS ${label} ${extra_properties}
                       DISCOVERY_TIMEOUT 60 TEST_PREFIX "tools.")
endforeach()

# The sweep tests' single-node Slurm (tools/slurm-local): each test starts it when it is not up
# (idempotent); this stops it once they are done.
add_test(NAME tools.slurm_local_stop COMMAND ${PROJECT_SOURCE_DIR}/tools/slurm-local stop)
set_tests_properties(tools.slurm_local_stop PROPERTIES FIXTURES_CLEANUP slurm_local LABELS e2e)
