# Every .cpp under src/ is part of the library: a new plant is one new file in
# src/plants/ plus its registration line in src/plants/registry.cpp.
file(GLOB_RECURSE NGRC_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(ngrc ${NGRC_SOURCES})
add_library(ngrc::ngrc ALIAS ngrc)
target_include_directories(ngrc PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(ngrc PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json
  PRIVATE fmt::fmt tomlplusplus::tomlplusplus TBB::tbb)
# Only io.cpp sees the version and hash, so a new commit recompiles one file.
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/io.cpp PROPERTIES COMPILE_DEFINITIONS
  "NGRC_VERSION=\"${PROJECT_VERSION}\";NGRC_GIT_HASH=\"${NGRC_GIT_HASH}\"")
target_compile_options(ngrc PRIVATE -Wall -Wextra -Wpedantic)
