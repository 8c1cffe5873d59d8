# apps/: the matgraph command line, one file per subcommand.
matgraph_sources(APP_SOURCES ${CMAKE_CURRENT_SOURCE_DIR})
add_executable(matgraph ${APP_SOURCES})
target_link_libraries(matgraph PRIVATE matgraph_nodes TBB::tbb)
