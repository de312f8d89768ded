# Examples are real programs; CI builds and runs each one (ctest -L example).
foreach(name control_henon custom_plant)
  add_executable(example_${name} ${name}.cpp)
  target_link_libraries(example_${name} PRIVATE ngrc::core)
  if(NGRC_BUILD_TESTS)
    add_test(NAME example.${name} COMMAND example_${name})
    set_tests_properties(example.${name} PROPERTIES LABELS example)
  endif()
endforeach()

# A plant in another process (Python 3) driven by `ngrc serve` over a pipe:
# it must settle at iteration 48, as the in-process run does.
find_package(Python3 COMPONENTS Interpreter)
if(NGRC_BUILD_TESTS AND Python3_Interpreter_FOUND)
  add_test(NAME example.serve_henon_plant
    COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/serve/henon_plant.py
      $<TARGET_FILE:ngrc_app>)
  set_tests_properties(example.serve_henon_plant PROPERTIES LABELS example
    PASS_REGULAR_EXPRESSION "first below 1% at iteration 48\\.")
endif()

# A C program that uses a header exported by the built `ngrc` (docs/export.md):
# the paper's Henon model with K = 0.9, compiled as C99 with -Werror -pedantic.
enable_language(C)
set(ngrc_c_example_dir ${CMAKE_CURRENT_BINARY_DIR}/c_controller)
file(MAKE_DIRECTORY ${ngrc_c_example_dir})
add_custom_command(OUTPUT ${ngrc_c_example_dir}/ngrc_controller.h
  COMMAND ngrc_app train --out ${ngrc_c_example_dir}/henon.json
  COMMAND ngrc_app export --model ${ngrc_c_example_dir}/henon.json --gain 0.9
    --out ${ngrc_c_example_dir}/ngrc_controller.h
  DEPENDS ngrc_app VERBATIM)
add_executable(example_c_controller c_controller/main.c ${ngrc_c_example_dir}/ngrc_controller.h)
set_target_properties(example_c_controller PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON
  C_EXTENSIONS OFF)
target_compile_options(example_c_controller PRIVATE -std=c99 -Wall -Wextra -Werror -pedantic)
target_include_directories(example_c_controller PRIVATE ${ngrc_c_example_dir})
target_link_libraries(example_c_controller PRIVATE m)
if(NGRC_BUILD_TESTS)
  add_test(NAME example.c_controller COMMAND example_c_controller)
  set_tests_properties(example.c_controller PROPERTIES LABELS example
    PASS_REGULAR_EXPRESSION "relative error first below 1% at iteration 48\n")
endif()
