# render/: the material model and everything that draws it. Knows nothing about graphs.
find_package(tinyobjloader CONFIG REQUIRED)  # OBJ meshes for render/trace
matgraph_sources(RENDER_SOURCES ${CMAKE_CURRENT_SOURCE_DIR})
add_library(matgraph_render SHARED ${RENDER_SOURCES})
target_include_directories(matgraph_render PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_link_libraries(matgraph_render
  PUBLIC OpenImageIO::OpenImageIO nlohmann_json::nlohmann_json glm::glm TBB::tbb
  PRIVATE OpenColorIO::OpenColorIO embree tinyobjloader::tinyobjloader Threads::Threads)
