find_package(GTest REQUIRED)
include(GoogleTest)

# One executable per tests/<concept>_test.cpp, all sharing test_helpers.hpp.
file(GLOB NGRC_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
foreach(source ${NGRC_TEST_SOURCES})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE ngrc::ngrc ngrc_cli GTest::gtest_main fmt::fmt)
  target_compile_definitions(${name} PRIVATE
    NGRC_SOURCE_DIR="${PROJECT_SOURCE_DIR}" NGRC_BINARY_DIR="${PROJECT_BINARY_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
endforeach()
