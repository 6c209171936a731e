# voxcam_sweep: plan-and-verify sweeps (issue 22): SWEEP.json and its variants, the output folder,
# the local worker pool and the Slurm engine, collect and its report. The variant itself runs
# through a callback (task.h): the CLI passes voxcam's run job.
voxcam_library(sweep
  SOURCES
    scene_path.cpp
    sweep_spec.cpp
    sweep_dir.cpp
    task.cpp
    results_table.cpp
    best.cpp
    sweep_report.cpp
    process.cpp
    local_engine.cpp
    slurm_engine.cpp
    slurm_queue.cpp
    sweep_status.cpp
  PUBLIC_DEPS voxcam::scene voxcam::core nlohmann_json::nlohmann_json)
