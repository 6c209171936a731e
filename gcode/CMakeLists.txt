# voxcam_gcode: lexer, parser, interpreter (modal state -> Moves), arcs, posts, cycle time.
voxcam_library(gcode
  SOURCES
    move.cpp
    lexer.cpp
    expression.cpp
    parser.cpp
    interpreter.cpp
    cutter_comp.cpp
    tool_header.cpp
    stock_header.cpp
    moves_jsonl.cpp
    arc.cpp
    number_format.cpp
    post.cpp
    cycle_time.cpp
    machine_profile.cpp
    tool_table.cpp
  PUBLIC_DEPS voxcam::core
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
