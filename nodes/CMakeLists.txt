# nodes/: free image functions (ImageBufAlgo style) and the node declarations that adapt them to the graph.
# Every .cpp below is picked up; a new node touches its own file and its test only.
matgraph_sources(NODE_SOURCES ${CMAKE_CURRENT_SOURCE_DIR})
add_library(matgraph_nodes SHARED ${NODE_SOURCES})
target_include_directories(matgraph_nodes PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_link_libraries(matgraph_nodes
  PUBLIC matgraph_graph matgraph_render
  PRIVATE OpenColorIO::OpenColorIO TBB::tbb Threads::Threads)
# As in render/: calls between this library's own functions bind locally (and inline); errno-free math.
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(matgraph_nodes PRIVATE -fno-semantic-interposition -fno-math-errno)
endif()
