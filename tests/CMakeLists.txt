find_package(GTest REQUIRED)
include(GoogleTest)

# One gtest binary per library folder, so a change to one area relinks one binary.
# Each test file under tests/<area>/ is picked up automatically.
function(matgraph_test_binary area)
  file(GLOB_RECURSE _srcs CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/${area}/*.cpp")
  if(NOT _srcs)
    return()
  endif()
  set(_name matgraph_test_${area})
  if(area STREQUAL "core")
    # core/ depends on nothing, and so do its tests (the shared helpers need OpenImageIO).
    add_executable(${_name} ${_srcs})
    target_link_libraries(${_name} PRIVATE matgraph_core GTest::gtest GTest::gtest_main)
    gtest_discover_tests(${_name} DISCOVERY_TIMEOUT 120 PROPERTIES TIMEOUT 600)
    return()
  endif()
  add_executable(${_name} ${_srcs} ${CMAKE_CURRENT_SOURCE_DIR}/support/test_support.cpp)
  target_include_directories(${_name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  # Each library's tests link that library alone: graph/ stands without materials or rendering, render/
  # without graphs. Tests that need the nodes or the CLI live in tests/nodes and tests/cli.
  if(area STREQUAL "graph")
    target_link_libraries(${_name} PRIVATE matgraph_graph)
  elseif(area STREQUAL "render")
    target_link_libraries(${_name} PRIVATE matgraph_render)
  else()
    target_link_libraries(${_name} PRIVATE matgraph_nodes OpenColorIO::OpenColorIO)
  endif()
  target_link_libraries(${_name} PRIVATE GTest::gtest GTest::gtest_main TBB::tbb)
  target_compile_definitions(${_name} PRIVATE
    MATGRAPH_TEST_PLUGIN_DIR="$<TARGET_FILE_DIR:matgraph_test_plugin>"
    MATGRAPH_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    MATGRAPH_CLI="$<TARGET_FILE:matgraph>")
  add_dependencies(${_name} matgraph_test_plugin)
  if(area STREQUAL "cli" OR area STREQUAL "studio")
    add_dependencies(${_name} matgraph)
  endif()
  # studio/ tests drive the server in-process and over HTTP (cpp-httplib's client).
  if(area STREQUAL "studio")
    target_link_libraries(${_name} PRIVATE matgraph_studio PkgConfig::HTTPLIB)
  endif()
  gtest_discover_tests(${_name} DISCOVERY_TIMEOUT 120 PROPERTIES TIMEOUT 600)
endfunction()

# The plug-in the graph tests load through MATGRAPH_PLUGIN_PATH. It lands in its own folder so that the
# path holds nothing else.
add_library(matgraph_test_plugin MODULE plugin/test_plugin.cpp)
target_link_libraries(matgraph_test_plugin PRIVATE matgraph_graph)
set_target_properties(matgraph_test_plugin PROPERTIES PREFIX "" LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/test_plugins)

foreach(area core graph render nodes cli studio)
  matgraph_test_binary(${area})
endforeach()

if(MATGRAPH_BUILD_PYTHON)
  add_test(NAME python_tests
           COMMAND ${MATGRAPH_PYTHON} -m pytest -q ${CMAKE_CURRENT_SOURCE_DIR}/python
           WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
  set_tests_properties(python_tests PROPERTIES
    ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;MATGRAPH_BUILD_DIR=${CMAKE_BINARY_DIR};MATGRAPH_SOURCE_DIR=${PROJECT_SOURCE_DIR};MATGRAPH_TEST_PLUGIN_DIR=${CMAKE_BINARY_DIR}/test_plugins"
    TIMEOUT 600)
endif()

# The studio end to end in a real browser (Debian's Chromium driven by playwright-core from studio/web's
# node_modules, which scripts/build.sh installs); it also writes the screenshot and the light-drag rate.
find_program(MATGRAPH_NODE NAMES node nodejs)
add_test(NAME studio_e2e
         COMMAND ${MATGRAPH_NODE} ${PROJECT_SOURCE_DIR}/studio/web/e2e/studio.e2e.mjs $<TARGET_FILE:matgraph>
                 ${CMAKE_BINARY_DIR}/studio_e2e.png ${CMAKE_BINARY_DIR}/studio_e2e.csv)
set_tests_properties(studio_e2e PROPERTIES TIMEOUT 300)
