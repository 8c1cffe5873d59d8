# apps/: the matgraph command line, one file per subcommand.
matgraph_sources(APP_SOURCES ${CMAKE_CURRENT_SOURCE_DIR})

# The default creation flow (samples/graphs/single_photo.json and the sub-graph files it uses) is built into
# the binary so `matgraph create` works from any folder.
set(_graphs ${PROJECT_SOURCE_DIR}/samples/graphs)
file(GLOB_RECURSE _flow_files RELATIVE ${_graphs} CONFIGURE_DEPENDS ${_graphs}/*.json)
set(MATGRAPH_FLOW_FILES "")
foreach(_f ${_flow_files})
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${_graphs}/${_f})
  file(READ ${_graphs}/${_f} _text)
  string(APPEND MATGRAPH_FLOW_FILES "    {\"${_f}\", R\"MATGRAPH_JSON(${_text})MATGRAPH_JSON\"},\n")
endforeach()
configure_file(${CMAKE_CURRENT_SOURCE_DIR}/default_flow.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/default_flow.cpp @ONLY)

add_executable(matgraph ${APP_SOURCES} ${CMAKE_CURRENT_BINARY_DIR}/default_flow.cpp)
target_link_libraries(matgraph PRIVATE matgraph_nodes TBB::tbb OpenImageIO::OpenImageIO)
