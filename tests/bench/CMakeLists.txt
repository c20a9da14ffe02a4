# stagvio_bench: one Google Benchmark executable; each stage adds its
# BM_<Stage>_... benchmarks here. Built by default, never run by CI.
add_executable(stagvio_bench
  bench_main.cpp
  bench_backend.cpp
  bench_foundation.cpp
)
stagvio_target_defaults(stagvio_bench)
target_include_directories(stagvio_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests/unit)
target_link_libraries(stagvio_bench PRIVATE stagvio::stagvio benchmark::benchmark)
