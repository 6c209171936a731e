# voxcam_simulator: stock, material removal (CPU OpenMP | CUDA), attribution, findings, stock
# files and the `voxcam simulate` job. Must not depend on planner or render (DESIGN.md).
voxcam_library(simulator
  SOURCES
    stock.cpp
    removal.cpp
    removal_cpu.cpp
    simulation.cpp
    engagement.cpp
    optimize_job.cpp
    optimize_report.cpp
    collision.cpp
    stock_io.cpp
    simulate_job.cpp
    job_common.cpp
    auto_blank.cpp
    rotary_table.cpp
    measure.cpp
    acceptance.cpp
    verify_job.cpp
  PUBLIC_DEPS voxcam::core voxcam::gcode nlohmann_json::nlohmann_json)
if(VOXCAM_HAVE_CUDA)
  target_sources(voxcam_simulator PRIVATE removal_cuda.cu)
  # No FMA contraction, so the kernel's arithmetic matches the CPU reference.
  set_source_files_properties(removal_cuda.cu PROPERTIES COMPILE_OPTIONS --fmad=false)
endif()
if(VOXCAM_HAVE_CUDA)
  # The measurement's per-sample kernel (measure_impl.h shared with measure.cpp); no FMA
  # contraction, so its arithmetic matches the CPU reference bit for bit.
  target_sources(voxcam_simulator PRIVATE measure_cuda.cu)
  set_source_files_properties(measure_cuda.cu PROPERTIES COMPILE_OPTIONS --fmad=false)
  # Its post passes (residual pre-filter on the part's BVH); small, compiled apart from the kernel.
  target_sources(voxcam_simulator PRIVATE measure_post_cuda.cu)
  set_source_files_properties(measure_post_cuda.cu PROPERTIES COMPILE_OPTIONS --fmad=false)
endif()
