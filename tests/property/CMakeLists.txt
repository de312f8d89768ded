# Property tests (RapidCheck): each checks a fast implementation in ngrc::core
# against a naive one on generated inputs. One GoogleTest executable per
# tests/property/<concept>_property_test.cpp, linked against ngrc::core only.
#
# The runs are reproducible: ctest passes a fixed RapidCheck seed and a bounded
# number of cases through RC_PARAMS. Running an executable by hand without
# RC_PARAMS searches with a fresh seed; a failure prints the seed (and the
# shrunk counterexample) to replay with RC_PARAMS="seed=<seed>".
find_package(GTest REQUIRED)
find_package(rapidcheck CONFIG REQUIRED)
include(GoogleTest)

set(NGRC_PROPERTY_RC_PARAMS "seed=20240611 max_success=200 max_size=100"
  CACHE STRING "RC_PARAMS for the property tests run by ctest")

file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_property_test.cpp)
foreach(source ${sources})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  target_link_libraries(${name} PRIVATE ngrc::core rapidcheck_gtest GTest::gtest_main)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
    PROPERTIES TIMEOUT 120 ENVIRONMENT "RC_PARAMS=${NGRC_PROPERTY_RC_PARAMS}")
endforeach()

# fixed_order.hpp and all_finite.hpp are internal to ngrc::core (src/core):
# the property tests that use them read them from there.
target_include_directories(fixed_order_property_test PRIVATE ${PROJECT_SOURCE_DIR}/src/core)
target_include_directories(all_finite_property_test PRIVATE ${PROJECT_SOURCE_DIR}/src/core)
target_include_directories(small_svd_property_test PRIVATE ${PROJECT_SOURCE_DIR}/src/core)
