# bench/: benchmarks print figures and write CSV (+ charts via bench/plot.py); never timed unit tests.
file(GLOB _bench_srcs CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cpp")
foreach(_src ${_bench_srcs})
  get_filename_component(_name ${_src} NAME_WE)
  add_executable(${_name} ${_src})
  target_link_libraries(${_name} PRIVATE matgraph_nodes TBB::tbb)
  target_compile_definitions(${_name} PRIVATE MATGRAPH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  if(_name STREQUAL "bench_trace")
    target_link_libraries(${_name} PRIVATE embree)  # it uses EmbreeScene, whose header includes Embree's
  endif()
  if(_name STREQUAL "bench_studio")
    target_link_libraries(${_name} PRIVATE matgraph_studio PkgConfig::HTTPLIB)
  endif()
endforeach()
