# An out-of-tree consumer of the installed ngrc package: it asks for the core
# only and must build with nothing but Eigen and nlohmann-json.
#
#   cmake --install build/release --prefix /tmp/ngrc-prefix
#   cmake -S tests/consumer -B /tmp/consumer -DCMAKE_PREFIX_PATH=/tmp/ngrc-prefix
#   cmake --build /tmp/consumer && /tmp/consumer/ngrc_consumer
#
# .ci/run does exactly this and then checks that the link line names neither
# TBB nor toml++.
cmake_minimum_required(VERSION 3.22)
project(ngrc_consumer LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(ngrc REQUIRED)
if(TARGET ngrc::experiments)
  message(FATAL_ERROR "find_package(ngrc) without COMPONENTS must give ngrc::core only")
endif()

# The program is the project's own example (examples/control_henon.cpp), so
# what a user reads is what CI builds against the installed package.
add_executable(ngrc_consumer ${CMAKE_CURRENT_SOURCE_DIR}/../../examples/control_henon.cpp)
target_link_libraries(ngrc_consumer PRIVATE ngrc::core)

# A plant of the user's own, registered at run time against the installed core.
add_executable(ngrc_consumer_custom_plant
  ${CMAKE_CURRENT_SOURCE_DIR}/../../examples/custom_plant.cpp)
target_link_libraries(ngrc_consumer_custom_plant PRIVATE ngrc::core)
