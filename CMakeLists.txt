cmake_minimum_required(VERSION 3.22)
project(ngrc VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(NGRC_BUILD_TESTS "Build the test suite" ON)
option(NGRC_BUILD_BENCH "Build the Google Benchmark suite" ON)
option(NGRC_BUILD_EXAMPLES "Build the examples" ON)
option(NGRC_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(NGRC_BUILD_FUZZERS "Build the libFuzzer harnesses in fuzz/ (clang only)" OFF)
set(NGRC_ARCH "" CACHE STRING
  "Instruction set, passed as -march=NGRC_ARCH (native, x86-64-v3, ...); empty: the compiler's default (SSE2 on x86-64)")

# No a*b + c is contracted into a fused multiply-add (GCC's default in C++ on
# a target with FMA, e.g. -march=haswell or aarch64). The ziggurat's tables
# and every kernel that sums in a fixed order (src/core/fixed_order.hpp) then
# give the same bits with or without NGRC_ARCH: `ngrc reproduce` writes the
# same bytes. Eigen's vectorised kernels (designs of more than 16 features)
# still follow the instruction set.
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  add_compile_options(-ffp-contract=off)
endif()
if(NGRC_ARCH)
  if(NOT NGRC_ARCH MATCHES "^[A-Za-z0-9_.-]+$")
    message(FATAL_ERROR "NGRC_ARCH='${NGRC_ARCH}' is not an instruction-set name for -march=")
  endif()
  add_compile_options(-march=${NGRC_ARCH})
endif()

if(NGRC_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()
# The fuzzers (fuzz/) need every library built with libFuzzer's coverage
# instrumentation and the sanitizers; the harnesses add -fsanitize=fuzzer.
if(NGRC_BUILD_FUZZERS)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "NGRC_BUILD_FUZZERS needs clang (cmake --preset fuzz)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
    -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(fmt REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(TBB REQUIRED)
find_package(CLI11 REQUIRED)
# Plants and features from equations (ngrc::core, linked privately).
find_package(muparser REQUIRED)
find_package(Threads REQUIRED)

# The git hash is recorded in every run.json; it is resolved at configure time.
execute_process(COMMAND git rev-parse --short=12 HEAD
  WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}
  OUTPUT_VARIABLE NGRC_GIT_HASH OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(NOT NGRC_GIT_HASH)
  set(NGRC_GIT_HASH "unknown")
endif()
# Re-run the configuration (and so refresh the hash) whenever HEAD moves.
foreach(git_file .git/HEAD .git/packed-refs .git/refs/heads)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${git_file})
    set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${git_file})
  endif()
endforeach()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/.git/HEAD)
  file(READ ${CMAKE_CURRENT_SOURCE_DIR}/.git/HEAD NGRC_GIT_HEAD_REF)
  if(NGRC_GIT_HEAD_REF MATCHES "^ref: ([^\n]+)")
    string(STRIP "${CMAKE_MATCH_1}" NGRC_GIT_REF)
    if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/.git/${NGRC_GIT_REF})
      set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/.git/${NGRC_GIT_REF})
    endif()
  endif()
endif()

include(GNUInstallDirs)
add_subdirectory(src)
add_subdirectory(apps)

if(NGRC_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
  add_subdirectory(tests/property)
endif()
if(NGRC_BUILD_FUZZERS)
  add_subdirectory(fuzz)
endif()
if(NGRC_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(NGRC_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()

include(CMakePackageConfigHelpers)
# The package: find_package(ngrc) gives ngrc::core;
# find_package(ngrc COMPONENTS experiments) adds ngrc::experiments.
install(TARGETS ngrc_core EXPORT ngrcCoreTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS ngrc_experiments EXPORT ngrcExperimentsTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/ngrc DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT ngrcCoreTargets NAMESPACE ngrc:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/ngrc)
install(EXPORT ngrcExperimentsTargets NAMESPACE ngrc:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/ngrc)
configure_package_config_file(cmake/ngrcConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/ngrcConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/ngrc)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/ngrcConfigVersion.cmake
  COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/ngrcConfig.cmake
  ${CMAKE_CURRENT_BINARY_DIR}/ngrcConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/ngrc)
