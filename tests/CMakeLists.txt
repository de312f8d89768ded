find_package(GTest REQUIRED)
include(GoogleTest)

# One executable per tests/<layer>/<concept>_test.cpp, linked against that
# layer only, so a core test cannot lean on the experiments or the CLI.
function(ngrc_add_tests layer)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${layer}/*_test.cpp)
  foreach(source ${sources})
    get_filename_component(name ${source} NAME_WE)
    add_executable(${name} ${source})
    target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    target_link_libraries(${name} PRIVATE ${ARGN} GTest::gtest_main fmt::fmt)
    target_compile_definitions(${name} PRIVATE
      NGRC_SOURCE_DIR="${PROJECT_SOURCE_DIR}" NGRC_BINARY_DIR="${PROJECT_BINARY_DIR}")
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
  endforeach()
endfunction()

ngrc_add_tests(core ngrc::core)
ngrc_add_tests(experiments ngrc::experiments)
ngrc_add_tests(paper ngrc_paper)
ngrc_add_tests(cli ngrc_cli)

# serve_test spawns the real binary (${NGRC_BINARY_DIR}/bin/ngrc).
add_dependencies(serve_test ngrc_app)
# data_cli_test runs the round trip once through the real binary too.
add_dependencies(data_cli_test ngrc_app)
# The expression test compares the evaluator with muparser's own Parser::Eval.
target_link_libraries(expression_test PRIVATE muparser::muparser)
