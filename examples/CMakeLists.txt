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

