# python/: the pybind11 module `matgraph`, built against Debian's interpreter.
set(Python_EXECUTABLE ${MATGRAPH_PYTHON})
set(PYBIND11_FINDPYTHON ON)
find_package(Python COMPONENTS Interpreter Development REQUIRED)
find_package(pybind11 CONFIG REQUIRED)
file(GLOB _py_srcs CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cpp")
pybind11_add_module(matgraph_python ${_py_srcs})
set_target_properties(matgraph_python PROPERTIES OUTPUT_NAME matgraph
                      LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python
                      BUILD_RPATH "$ORIGIN/../lib")
target_link_libraries(matgraph_python PRIVATE matgraph_nodes TBB::tbb)
