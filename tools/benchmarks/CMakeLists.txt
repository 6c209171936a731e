# voxcam_bench: plain-timer benchmarks printed as a table (tools/bench). No imgcodecs/OSMesa, so
# the binary travels in the device bundle. One bench_<topic>.cpp per topic: add yours to the list.
add_executable(voxcam_bench
  bench_main.cpp
  bench_gcode.cpp
  bench_sdf.cpp
  bench_sdf_sample.cpp
  bench_mesh.cpp
  bench_sim.cpp
  bench_plan.cpp
  bench_relief.cpp
  bench_measure.cpp
  bench_sweep.cpp
  bench_scenes.cpp
  bench_optimize.cpp
)
target_link_libraries(voxcam_bench PRIVATE voxcam::core voxcam::gcode voxcam_warnings)
target_link_libraries(voxcam_bench PRIVATE voxcam::simulator)
target_link_libraries(voxcam_bench PRIVATE voxcam::planner)
target_link_libraries(voxcam_bench PRIVATE voxcam::relief_core)  # not voxcam::relief: no imgcodecs
target_link_libraries(voxcam_bench PRIVATE voxcam::sweep)
# The sweep overhead case runs the CLI when it is built (skipped otherwise).
target_compile_definitions(voxcam_bench PRIVATE VOXCAM_EXE="$<TARGET_FILE:voxcam>")
# The scenes case runs every bundled scene (VOXCAM_SCENES_DIR overrides it on a device host).
target_compile_definitions(voxcam_bench PRIVATE VOXCAM_SCENES_DIR="${PROJECT_SOURCE_DIR}/scenes")
# voxcam_render_bench: the render benchmark, its own executable because voxcam_bench must not link
# OSMesa/imgcodecs (it travels to the device machine). Usage: voxcam_render_bench [TRIANGLES [WxH]]
add_executable(voxcam_render_bench render_bench.cpp)
target_link_libraries(voxcam_render_bench PRIVATE voxcam::render voxcam_warnings)
