# The CLI is a library of subcommands (testable in-process through
# ngrc::cli::run) plus a one-line main. Its syntax lives here, not in the core.
file(GLOB NGRC_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM NGRC_CLI_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)
add_library(ngrc_cli STATIC ${NGRC_CLI_SOURCES})
target_include_directories(ngrc_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ngrc_cli PUBLIC ngrc_paper CLI11::CLI11 fmt::fmt)
target_compile_options(ngrc_cli PRIVATE -Wall -Wextra -Wpedantic)

add_executable(ngrc_app main.cpp)
set_target_properties(ngrc_app PROPERTIES OUTPUT_NAME ngrc RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
target_link_libraries(ngrc_app PRIVATE ngrc_cli)
install(TARGETS ngrc_app RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
