add_subdirectory(scene)
add_subdirectory(sweep)

# The voxcam CLI: links every library; each subcommand lives in its own cli/cmd_<name>.cpp.
add_executable(voxcam
  cli/main.cpp
  cli/cmd_gcode.cpp
  cli/cmd_plan.cpp
  cli/cmd_relief.cpp
  cli/cmd_simulate.cpp
  cli/cmd_optimize.cpp
  cli/cmd_verify.cpp
  cli/cmd_run.cpp
  cli/cmd_render.cpp
  cli/cmd_report.cpp
  cli/cmd_mesh.cpp
  cli/cmd_tool.cpp
  cli/cmd_sweep.cpp
  cli/render_api.cpp
  cli/run_job.cpp
  cli/program_args.cpp)
target_link_libraries(voxcam PRIVATE voxcam::core voxcam::gcode voxcam::planner voxcam::simulator
  voxcam::scene voxcam::sweep voxcam_warnings CLI11::CLI11 nlohmann_json::nlohmann_json)
# OSMesa (LLVM) and OpenCV imgcodecs (GDAL, ...) cost ~0.2 s of CPU to load: the CLI loads them
# from two plugin modules beside it, only in the commands that need them (render/render_module.h,
# planner/relief/image_load.h). Sanitizer builds link them in (one module, one set of globals).
if(VOXCAM_SANITIZE)
  set(VOXCAM_CLI_MODULES_DEFAULT OFF)
else()
  set(VOXCAM_CLI_MODULES_DEFAULT ON)
endif()
option(VOXCAM_CLI_MODULES "voxcam loads render/ and imgcodecs as plugin modules"
  ${VOXCAM_CLI_MODULES_DEFAULT})
if(VOXCAM_CLI_MODULES)
  target_link_libraries(voxcam PRIVATE voxcam_relief_job)
  # The render module holds render/'s objects only; what they call in core, gcode and simulator
  # resolves against the executable: all of those archives are linked in and exported.
  set_target_properties(voxcam PROPERTIES ENABLE_EXPORTS ON)
  target_link_options(voxcam PRIVATE "LINKER:--whole-archive" $<TARGET_FILE:voxcam_core>
    $<TARGET_FILE:voxcam_gcode> $<TARGET_FILE:voxcam_simulator> "LINKER:--no-whole-archive")
  add_library(voxcam_render_module MODULE ${PROJECT_SOURCE_DIR}/render/render_module.cpp)
  target_link_libraries(voxcam_render_module PRIVATE voxcam_options voxcam_warnings
    $<TARGET_FILE:voxcam_render> opencv_imgcodecs opencv_imgproc opencv_core PkgConfig::OSMESA
    CGAL::CGAL Eigen3::Eigen voxcam_openmp)
  add_dependencies(voxcam_render_module voxcam_render)
  set_target_properties(voxcam_render_module PROPERTIES PREFIX "" OUTPUT_NAME voxcam-render
    LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  add_dependencies(voxcam voxcam_render_module voxcam_imgcodecs_module)
else()
  target_link_libraries(voxcam PRIVATE voxcam::render voxcam::relief)
  target_compile_definitions(voxcam PRIVATE VOXCAM_RENDER_LINKED=1)
endif()

# Benchmarks (tools/bench runs them). Kept off imgcodecs/OSMesa so they travel to the device.
if(VOXCAM_BENCH)
  add_subdirectory(benchmarks)
endif()
