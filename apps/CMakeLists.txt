# apps/: the matgraph command line, one file per subcommand.
matgraph_sources(APP_SOURCES ${CMAKE_CURRENT_SOURCE_DIR})

# The default creation flow is built into the binary so `matgraph create` works from any folder.
set(_flow ${PROJECT_SOURCE_DIR}/samples/graphs/single_photo.json)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${_flow})
file(READ ${_flow} MATGRAPH_FLOW_JSON)
configure_file(${CMAKE_CURRENT_SOURCE_DIR}/default_flow.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/default_flow.cpp @ONLY)

add_executable(matgraph ${APP_SOURCES} ${CMAKE_CURRENT_BINARY_DIR}/default_flow.cpp)
target_link_libraries(matgraph PRIVATE matgraph_nodes matgraph_studio TBB::tbb OpenImageIO::OpenImageIO)
