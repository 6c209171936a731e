# The voxcam CLI: links every library; each subcommand lives in its own cli_<name>.cpp.
add_executable(voxcam
  cli/main.cpp)
target_link_libraries(voxcam PRIVATE voxcam::core voxcam::gcode voxcam::planner voxcam::simulator
  voxcam::render voxcam_warnings CLI11::CLI11 nlohmann_json::nlohmann_json)

# Benchmarks (tools/bench runs them). Kept off imgcodecs/OSMesa so they travel to the device.
if(VOXCAM_BENCH)
  add_subdirectory(bench)
endif()
