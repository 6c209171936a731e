add_subdirectory(scene)

# The voxcam CLI: links every library; each subcommand lives in its own cli/cmd_<name>.cpp.
add_executable(voxcam
  cli/main.cpp
  cli/cmd_gcode.cpp
  cli/cmd_plan.cpp
  cli/cmd_relief.cpp
  cli/cmd_simulate.cpp
  cli/cmd_verify.cpp
  cli/cmd_run.cpp
  cli/cmd_render.cpp
  cli/cmd_report.cpp
  cli/cmd_mesh.cpp
  cli/cmd_tool.cpp
  cli/run_job.cpp)
target_link_libraries(voxcam PRIVATE voxcam::core voxcam::gcode voxcam::planner voxcam::simulator
  voxcam::render voxcam::relief voxcam::scene voxcam_warnings CLI11::CLI11 nlohmann_json::nlohmann_json)

# Benchmarks (tools/bench runs them). Kept off imgcodecs/OSMesa so they travel to the device.
if(VOXCAM_BENCH)
  add_subdirectory(benchmarks)
endif()
