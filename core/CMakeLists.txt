# core/: the primitives that graph/, render/ and nodes/ share, one copy each (constants, colour curves,
# luminance, random numbers, curves, Sobel, the atomic file writer). Depends on nothing of the project.
matgraph_sources(CORE_SOURCES ${CMAKE_CURRENT_SOURCE_DIR})
if(CORE_SOURCES)
  add_library(matgraph_core SHARED ${CORE_SOURCES})
  set(_scope PUBLIC)
  if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    target_compile_options(matgraph_core PRIVATE -fno-semantic-interposition -fno-math-errno)
  endif()
else()
  add_library(matgraph_core INTERFACE)  # header-only until the first .cpp lands
  set(_scope INTERFACE)
endif()
target_include_directories(matgraph_core ${_scope} $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
# json_strict.h exposes nlohmann::json (an outside library, not a project one: core/ still depends on
# nothing of matgraph).
target_link_libraries(matgraph_core ${_scope} nlohmann_json::nlohmann_json)
# parallel.h hands out TBB task arenas.
target_link_libraries(matgraph_core ${_scope} TBB::tbb)
