# voxcam_bench: plain-timer benchmarks printed as a table (tools/bench). No imgcodecs/OSMesa.
add_executable(voxcam_bench bench_main.cpp)
target_link_libraries(voxcam_bench PRIVATE voxcam::core voxcam::gcode voxcam_warnings)
