find_package(benchmark REQUIRED)
add_executable(ngrc_bench ngrc_bench.cpp large_fit_bench.cpp sweep_bench.cpp rng_bench.cpp)
target_include_directories(ngrc_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests)  # heap_counter.hpp
target_link_libraries(ngrc_bench PRIVATE ngrc::core benchmark::benchmark)

# Per-measurement latency of `ngrc serve` through a pipe, beside `cat`.
add_executable(serve_bench serve_bench.cpp)
target_link_libraries(serve_bench PRIVATE benchmark::benchmark)
target_compile_definitions(serve_bench PRIVATE NGRC_BINARY_DIR="${PROJECT_BINARY_DIR}")
add_dependencies(serve_bench ngrc_app)
