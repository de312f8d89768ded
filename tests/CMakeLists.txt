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

# ---- The C export (docs/export.md) ------------------------------------------
# The headers are generated at build time by the built `ngrc` from models it
# trains, compiled as C99 with -Werror -pedantic (two translation units, to
# show that several may include them) and as C++ (the test itself, -Werror),
# and compared with the library bit for bit on random measurements.
enable_language(C)
set(ngrc_export_dir ${CMAKE_CURRENT_BINARY_DIR}/export)
file(MAKE_DIRECTORY ${ngrc_export_dir})
function(ngrc_export_model name)
  add_custom_command(OUTPUT ${ngrc_export_dir}/${name}.json
    COMMAND ngrc_app train ${ARGN} --out ${ngrc_export_dir}/${name}.json
    DEPENDS ngrc_app VERBATIM)
endfunction()
set(ngrc_export_headers "")
function(ngrc_export_header name model)
  add_custom_command(OUTPUT ${ngrc_export_dir}/${name}.h
    COMMAND ngrc_app export --model ${ngrc_export_dir}/${model}.json --prefix ${name}
      --out ${ngrc_export_dir}/${name}.h ${ARGN}
    DEPENDS ngrc_app ${ngrc_export_dir}/${model}.json VERBATIM)
  set(ngrc_export_headers ${ngrc_export_headers} ${ngrc_export_dir}/${name}.h PARENT_SCOPE)
endfunction()
# The paper's Henon model; a MIMO increment model with delay taps, cubic
# monomials and user terms; a model with a term for every muparser builtin.
# Gains, limits and terms are repeated in export/c_export_header_test.cpp.
ngrc_export_model(henon)
ngrc_export_model(mimo --plant henon-mimo --taps 2 --skip 2 --orders 2,3 --increment
  "--feature=sin(x)" "--feature=abs(y)" "--feature=x^3" "--feature=exp(-y^2)"
  "--feature=min(x,y,0.5)" "--feature=max(x,-y)" --alpha 1e-6 --points 200)
ngrc_export_model(terms --orders 2 --alpha 1e-6 --points 200
  "--feature=sin(x)" "--feature=cos(y)" "--feature=tan(x/4)" "--feature=asin(x/2)"
  "--feature=acos(y/2)" "--feature=atan(x)" "--feature=sinh(x)" "--feature=cosh(y)"
  "--feature=tanh(x)" "--feature=asinh(x)" "--feature=acosh(2+y^2)" "--feature=atanh(x/2)"
  "--feature=log2(2+x)" "--feature=log10(2+y)" "--feature=ln(2+x)" "--feature=log(3+y)"
  "--feature=sqrt(x^2+y^2)" "--feature=sign(x)*y" "--feature=rint(3*x)" "--feature=abs(x-y)"
  "--feature=sum(x,y,1)" "--feature=avg(x,y)" "--feature=atan2(y,x)" "--feature=x^4"
  "--feature=x > 0 ? x : 0.5*y" "--feature=x < y ? (y > 0.5 ? x*y : -y) : 2*x+1"
  "--feature=(x < y) && (y < 0.5)" "--feature=x >= 0 || y <= 0" "--feature=x != y"
  "--feature=abs(x)^1.5" "--feature=_pi*x-_e" "--feature=-x/(1+y^2)" "--feature=2^x")
ngrc_export_header(henon henon --gain 0.9)
ngrc_export_header(henon_limited henon --gain 0.9 --u-min -1 --u-max 1.5 --u-rate 1)
ngrc_export_header(mimo mimo --gain 0.5,0.1$<SEMICOLON>-0.2,0.3)
ngrc_export_header(mimo_limited mimo --gain 0.5,0.1$<SEMICOLON>-0.2,0.3 --u-max 2
  --u-rate 0.5,1)
ngrc_export_header(terms terms --gain 0.8)

add_library(ngrc_export_c99 STATIC export/export_wrappers.c export/export_second_tu.c
  ${ngrc_export_headers})
set_target_properties(ngrc_export_c99 PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON
  C_EXTENSIONS OFF)
target_compile_options(ngrc_export_c99 PRIVATE -std=c99 -Wall -Wextra -Werror -pedantic)
target_include_directories(ngrc_export_c99 PRIVATE ${ngrc_export_dir}
  ${CMAKE_CURRENT_SOURCE_DIR}/export)
add_executable(c_export_header_test export/c_export_header_test.cpp ${ngrc_export_headers})
target_compile_options(c_export_header_test PRIVATE -Wall -Wextra -Werror)
target_include_directories(c_export_header_test PRIVATE ${ngrc_export_dir}
  ${CMAKE_CURRENT_SOURCE_DIR}/export ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(c_export_header_test PRIVATE ngrc_export_c99 ngrc::core GTest::gtest_main
  fmt::fmt m)
target_compile_definitions(c_export_header_test PRIVATE NGRC_EXPORT_DIR="${ngrc_export_dir}"
  NGRC_SOURCE_DIR="${PROJECT_SOURCE_DIR}" NGRC_BINARY_DIR="${PROJECT_BINARY_DIR}")
gtest_discover_tests(c_export_header_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)

# scripts/compare_results.py, the regression check of `ngrc reproduce`
# (README, "Checking a change"); no bytecode is written into the source tree.
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  add_test(NAME scripts.compare_results
    COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/scripts/compare_results_test.py)
  set_tests_properties(scripts.compare_results PROPERTIES ENVIRONMENT PYTHONDONTWRITEBYTECODE=1)
endif()
