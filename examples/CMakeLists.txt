# Examples are real programs; CI builds and runs each one (ctest -L example).
foreach(name control_henon custom_plant)
  add_executable(example_${name} ${name}.cpp)
  target_link_libraries(example_${name} PRIVATE ngrc::core)
  if(NGRC_BUILD_TESTS)
    add_test(NAME example.${name} COMMAND example_${name})
    set_tests_properties(example.${name} PROPERTIES LABELS example)
  endif()
endforeach()
