# ngrc::core depends on Eigen and nlohmann-json only. fmt formats its messages
# but is used header-only and privately, so it never reaches a consumer's link
# line or its find_package calls.
file(GLOB_RECURSE NGRC_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(ngrc_core ${NGRC_CORE_SOURCES})
add_library(ngrc::core ALIAS ngrc_core)
set_target_properties(ngrc_core PROPERTIES EXPORT_NAME core OUTPUT_NAME ngrc_core)
target_include_directories(ngrc_core PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(ngrc_core PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json
  PRIVATE $<BUILD_INTERFACE:fmt::fmt-header-only>)
# Only io.cpp sees the version and hash, so a new commit recompiles one file.
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/io.cpp PROPERTIES COMPILE_DEFINITIONS
  "NGRC_VERSION=\"${PROJECT_VERSION}\";NGRC_GIT_HASH=\"${NGRC_GIT_HASH}\"")
target_compile_options(ngrc_core PRIVATE -Wall -Wextra -Wpedantic)
