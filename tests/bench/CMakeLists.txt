# stagvio_bench: one Google Benchmark executable; each stage adds its
# BM_<Stage>_... benchmarks here. Built by default, never run by CI.
add_executable(stagvio_bench
  bench_main.cpp
  bench_backend.cpp
  bench_foundation.cpp
  bench_front_end.cpp
  bench_models.cpp
  bench_pipeline.cpp
  bench_prompt_to_mask.cpp
  bench_prompt_tracker.cpp
  bench_sim.cpp
  ${PROJECT_SOURCE_DIR}/tests/support/test_paths.cpp
)
stagvio_target_defaults(stagvio_bench)
# Paths are compile definitions of single files, so that the rest compile
# identically in any checkout (a compiler cache shares them).
set_source_files_properties(${PROJECT_SOURCE_DIR}/tests/support/test_paths.cpp PROPERTIES
  COMPILE_DEFINITIONS STAGVIO_TEST_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_include_directories(stagvio_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(stagvio_bench PRIVATE stagvio_internal
  opencv_imgproc opencv_imgcodecs opencv_videoio opencv_features2d opencv_video opencv_calib3d Ceres::ceres benchmark::benchmark)
# bench_front_end.cpp reads real frames from ../shared when present.
set_source_files_properties(bench_front_end.cpp bench_pipeline.cpp PROPERTIES
  COMPILE_DEFINITIONS STAGVIO_BENCH_DEFAULT_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared")

# stagvio_track_drift: KLT track drift against exact projections on a
# rendered drive, and the estimator on both (docs/frontend.md). Prints figures.
add_executable(stagvio_track_drift track_drift.cpp)
stagvio_target_defaults(stagvio_track_drift)
target_link_libraries(stagvio_track_drift PRIVATE stagvio_internal opencv_imgproc)

# stagvio_stereo_gating: the share of the stereo matcher's cam1 observations
# on moving objects of a simulated stereo sequence, against cam0's
# (docs/frontend.md, "Stereo matching"). Prints figures.
add_executable(stagvio_stereo_gating stereo_gating.cpp)
stagvio_target_defaults(stagvio_stereo_gating)
target_link_libraries(stagvio_stereo_gating PRIVATE stagvio_internal opencv_imgcodecs)
