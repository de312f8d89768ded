# libFuzzer harnesses (clang, ASan + UBSan), one executable per
# fuzz/fuzz_<name>.cpp, each with a seed corpus in fuzz/corpus/<name>/.
# Configure with `cmake --preset fuzz` (NGRC_BUILD_FUZZERS=ON, clang++), build
# with `cmake --build --preset fuzz`, and run one with e.g.
#
#   cp -r fuzz/corpus/model /tmp/model && build/fuzz/fuzz/fuzz_model /tmp/model -max_total_time=60
#
# (libFuzzer adds new inputs to the first corpus folder, hence the copy).
# `.ci/run` runs each harness for a bounded time; a crash fails CI.
#
# A harness accepts ngrc::InputError as the answer to bad input. Anything else
# is a finding: a crash, a sanitizer report, any other exception, or a broken
# invariant (reported by ngrc_fuzz::finding, which aborts).
file(GLOB harnesses CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)
foreach(source ${harnesses})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE NGRC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endforeach()

# Each harness links the layer it fuzzes.
target_link_libraries(fuzz_model PRIVATE ngrc::core)
target_link_libraries(fuzz_csv PRIVATE ngrc::core)
target_link_libraries(fuzz_trajectory PRIVATE ngrc::core)
# The expression harness compares with muparser's own Parser::Eval.
target_link_libraries(fuzz_expression PRIVATE ngrc::core muparser::muparser)
target_link_libraries(fuzz_experiment_toml PRIVATE ngrc::experiments)
target_link_libraries(fuzz_experiment_set PRIVATE ngrc::experiments)
# The CLI's number validator is compiled in from apps/ngrc (the CLI library
# itself would bring the whole paper application with it).
target_sources(fuzz_cli_values PRIVATE ${PROJECT_SOURCE_DIR}/apps/ngrc/flag_values.cpp)
target_include_directories(fuzz_cli_values PRIVATE ${PROJECT_SOURCE_DIR}/apps/ngrc)
target_link_libraries(fuzz_cli_values PRIVATE ngrc::experiments CLI11::CLI11 fmt::fmt)
# The serve line protocol is compiled in from apps/ngrc (transport-free; no CLI11).
target_sources(fuzz_serve_line PRIVATE ${PROJECT_SOURCE_DIR}/apps/ngrc/serve.cpp)
target_include_directories(fuzz_serve_line PRIVATE ${PROJECT_SOURCE_DIR}/apps/ngrc)
target_link_libraries(fuzz_serve_line PRIVATE ngrc::core fmt::fmt)

# `cmake --build --preset fuzz` builds this target: every harness, and only
# the libraries they need.
add_custom_target(fuzzers)
foreach(source ${harnesses})
  get_filename_component(name ${source} NAME_WE)
  add_dependencies(fuzzers ${name})
endforeach()
