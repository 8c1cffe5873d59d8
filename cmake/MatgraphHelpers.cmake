# matgraph_sources(VAR DIR): every .cpp under DIR, re-globbed at build time so that adding a node file
# needs no edit to any CMakeLists.
function(matgraph_sources out dir)
  file(GLOB_RECURSE _srcs CONFIGURE_DEPENDS "${dir}/*.cpp")
  set(${out} ${_srcs} PARENT_SCOPE)
endfunction()

# Debian 12's OpenImageIO and OpenColorIO CMake exports name include folders that do not exist
# (/usr/include/opencv4 without libopencv-dev, a bare /include). Drop those so targets can link them.
function(matgraph_drop_missing_includes target)
  if(NOT TARGET ${target})
    return()
  endif()
  get_target_property(_dirs ${target} INTERFACE_INCLUDE_DIRECTORIES)
  if(NOT _dirs)
    return()
  endif()
  set(_kept)
  foreach(_d ${_dirs})
    if(EXISTS "${_d}" OR _d MATCHES "\\$<")
      list(APPEND _kept "${_d}")
    endif()
  endforeach()
  set_target_properties(${target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_kept}")
endfunction()
