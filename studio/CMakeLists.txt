# studio/: `matgraph serve`, the live studio: an HTTP server (server/) and the page it serves (web/).
add_subdirectory(server)
