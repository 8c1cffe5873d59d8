# matgraph_sources(VAR DIR): every .cpp under DIR, re-globbed at build time so that adding a node file
# needs no edit to any CMakeLists.
function(matgraph_sources out dir)
  file(GLOB_RECURSE _srcs CONFIGURE_DEPENDS "${dir}/*.cpp")
  set(${out} ${_srcs} PARENT_SCOPE)
endfunction()
