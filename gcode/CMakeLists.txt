# voxcam_gcode: lexer, parser, interpreter (modal state -> Moves), arcs, posts, cycle time.
voxcam_library(gcode
  SOURCES
    move.cpp
  PUBLIC_DEPS voxcam::core
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
