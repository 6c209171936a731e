# voxcam_scene: scene files (checked JSON, json_reader.h) and the built-in parts. The `voxcam run`
# job that chains planner, relief, verify and report is tools/cli/run_job.cpp (the CLI is the one
# place that links every library).
voxcam_library(scene
  SOURCES
    json_reader.cpp
    scene.cpp
    scene_parts.cpp
  PUBLIC_DEPS voxcam::core voxcam::planner nlohmann_json::nlohmann_json)
