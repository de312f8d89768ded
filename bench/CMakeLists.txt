find_package(benchmark REQUIRED)
add_executable(ngrc_bench ngrc_bench.cpp)
target_link_libraries(ngrc_bench PRIVATE ngrc::core benchmark::benchmark)
