# studio/server/: the studio's state, render thread, folder watch and HTTP routes (cpp-httplib).
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET GLOBAL cpp-httplib)
matgraph_sources(STUDIO_SOURCES ${CMAKE_CURRENT_SOURCE_DIR})
add_library(matgraph_studio SHARED ${STUDIO_SOURCES})
target_include_directories(matgraph_studio PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
# No symbol of matgraph_nodes is called by name, but its node declarations (material_assemble's) are read
# from the registry its static initialisers fill: keep it linked even under --as-needed.
target_link_libraries(matgraph_studio PUBLIC "-Wl,--no-as-needed" matgraph_nodes "-Wl,--as-needed"
                      PRIVATE PkgConfig::HTTPLIB Threads::Threads)
# The built page; a binary moved elsewhere finds it beside itself (../share/matgraph/studio) instead.
target_compile_definitions(matgraph_studio PRIVATE MATGRAPH_STUDIO_WEB_DIR="${PROJECT_SOURCE_DIR}/studio/web/dist")
# The linker flags around matgraph_nodes give CMake a build RPATH it cannot rewrite at install time; the
# install RPATH ($ORIGIN/../lib) also finds the libraries in the build tree, so use it from the start.
set_target_properties(matgraph_studio PROPERTIES BUILD_WITH_INSTALL_RPATH ON)
