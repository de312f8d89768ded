# The paper's reproduction (Kent, Barbosa & Gauthier, Chaos 2024) as an
# application-private library on top of ngrc::experiments: its figure
# configurations, the paper's values, the claims, the report and the plots.
# Not installed.
file(GLOB NGRC_PAPER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(ngrc_paper STATIC ${NGRC_PAPER_SOURCES})
target_include_directories(ngrc_paper PUBLIC ${PROJECT_SOURCE_DIR}/apps)
target_link_libraries(ngrc_paper PUBLIC ngrc::experiments PRIVATE fmt::fmt TBB::tbb)
target_compile_options(ngrc_paper PRIVATE -Wall -Wextra -Wpedantic)
