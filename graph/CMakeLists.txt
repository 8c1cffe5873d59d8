# graph/: the dataflow core. Knows nothing about materials or rendering.
matgraph_sources(GRAPH_SOURCES ${CMAKE_CURRENT_SOURCE_DIR})
add_library(matgraph_graph SHARED ${GRAPH_SOURCES})
target_include_directories(matgraph_graph PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_link_libraries(matgraph_graph
  PUBLIC matgraph_core OpenImageIO::OpenImageIO nlohmann_json::nlohmann_json
  PRIVATE TBB::tbb ${CMAKE_DL_LIBS} Threads::Threads)
# As in render/: calls between this library's own functions bind locally (and inline); errno-free math.
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(matgraph_graph PRIVATE -fno-semantic-interposition -fno-math-errno)
endif()
