# ngrc::experiments: the Monte-Carlo engine (TBB) and the experiment kinds
# configured by TOML (toml++), on top of ngrc::core.
file(GLOB NGRC_EXPERIMENTS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(ngrc_experiments ${NGRC_EXPERIMENTS_SOURCES})
add_library(ngrc::experiments ALIAS ngrc_experiments)
set_target_properties(ngrc_experiments PROPERTIES EXPORT_NAME experiments OUTPUT_NAME ngrc_experiments)
target_link_libraries(ngrc_experiments PUBLIC ngrc::core
  PRIVATE fmt::fmt tomlplusplus::tomlplusplus TBB::tbb)
target_compile_options(ngrc_experiments PRIVATE -Wall -Wextra -Wpedantic)
