# stagvio_bench: one Google Benchmark executable; each stage adds its
# BM_<Stage>_... benchmarks here. Built by default, never run by CI.
add_executable(stagvio_bench
  bench_main.cpp
  bench_backend.cpp
  bench_foundation.cpp
  bench_front_end.cpp
  bench_models.cpp
  bench_prompt_to_mask.cpp
  bench_prompt_tracker.cpp
  bench_sim.cpp
)
stagvio_target_defaults(stagvio_bench)
target_compile_definitions(stagvio_bench PRIVATE STAGVIO_TEST_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_include_directories(stagvio_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests/unit)
target_link_libraries(stagvio_bench PRIVATE stagvio::stagvio benchmark::benchmark)
# bench_front_end.cpp reads real frames from ../shared when present.
target_compile_definitions(stagvio_bench PRIVATE
  STAGVIO_BENCH_DEFAULT_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared")
