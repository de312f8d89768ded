# The paper's reproduction (Kent, Barbosa & Gauthier, Chaos 2024) as an
# application-private library on top of ngrc::experiments: its figure
# configurations, the paper's values, the claims, the report and the plots.
# Not installed.
#
# The data files (figures/*.toml, paper_values.toml, plots/*.gp) are embedded
# into the library at build time (embed.cmake), so the binary does not depend
# on the source tree at run time.
file(GLOB NGRC_PAPER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
file(GLOB NGRC_PAPER_DATA CONFIGURE_DEPENDS RELATIVE ${CMAKE_CURRENT_SOURCE_DIR}
  ${CMAKE_CURRENT_SOURCE_DIR}/figures/*.toml ${CMAKE_CURRENT_SOURCE_DIR}/plots/*.gp)
list(APPEND NGRC_PAPER_DATA paper_values.toml)
list(SORT NGRC_PAPER_DATA)
set(NGRC_PAPER_EMBEDDED ${CMAKE_CURRENT_BINARY_DIR}/embedded_data.cpp)
list(TRANSFORM NGRC_PAPER_DATA PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/ OUTPUT_VARIABLE NGRC_PAPER_DATA_PATHS)
add_custom_command(OUTPUT ${NGRC_PAPER_EMBEDDED}
  COMMAND ${CMAKE_COMMAND} -DROOT=${CMAKE_CURRENT_SOURCE_DIR} -DOUT=${NGRC_PAPER_EMBEDDED}
    "-DFILES=${NGRC_PAPER_DATA}" -P ${CMAKE_CURRENT_SOURCE_DIR}/embed.cmake
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/embed.cmake ${NGRC_PAPER_DATA_PATHS}
  COMMENT "Embedding the paper's configurations, values and plot templates"
  VERBATIM)
add_library(ngrc_paper STATIC ${NGRC_PAPER_SOURCES} ${NGRC_PAPER_EMBEDDED})
target_include_directories(ngrc_paper PUBLIC ${PROJECT_SOURCE_DIR}/apps)
target_link_libraries(ngrc_paper PUBLIC ngrc::experiments
  PRIVATE fmt::fmt TBB::tbb tomlplusplus::tomlplusplus)
target_compile_options(ngrc_paper PRIVATE -Wall -Wextra -Wpedantic)
