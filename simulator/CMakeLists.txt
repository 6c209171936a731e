# voxcam_simulator: see DESIGN.md. Placeholder until its issue lands.
voxcam_library(simulator
  SOURCES
    simulator.cpp
  PUBLIC_DEPS voxcam::core)
target_link_libraries(voxcam_simulator PUBLIC voxcam::gcode)
