find_package(benchmark REQUIRED)
add_executable(ngrc_bench ngrc_bench.cpp)
target_include_directories(ngrc_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests)  # allocation_counter.hpp
target_link_libraries(ngrc_bench PRIVATE ngrc::core benchmark::benchmark)
