# render/: the material model and everything that draws it. Knows nothing about graphs.
find_package(tinyobjloader CONFIG REQUIRED)  # OBJ meshes for render/trace
matgraph_sources(RENDER_SOURCES ${CMAKE_CURRENT_SOURCE_DIR})
add_library(matgraph_render SHARED ${RENDER_SOURCES})
target_include_directories(matgraph_render PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_link_libraries(matgraph_render
  PUBLIC matgraph_core OpenImageIO::OpenImageIO nlohmann_json::nlohmann_json glm::glm TBB::tbb
  PRIVATE OpenColorIO::OpenColorIO embree tinyobjloader::tinyobjloader Threads::Threads)
# The shading loops call across translation units of this library (brdf.cpp -> shading.cpp): without
# semantic interposition those calls bind locally and inline; errno-free math lets sqrt inline too.
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(matgraph_render PRIVATE -fno-semantic-interposition -fno-math-errno)
endif()
