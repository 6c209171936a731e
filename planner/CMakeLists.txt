# voxcam_planner: see DESIGN.md. Placeholder until its issue lands.
voxcam_library(planner
  SOURCES
    planner.cpp
  PUBLIC_DEPS voxcam::core)
target_link_libraries(voxcam_planner PUBLIC voxcam::gcode)
