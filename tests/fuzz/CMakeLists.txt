# tests/fuzz/: one libFuzzer target per parser (scripts/fuzz.sh builds them with Clang into build-asan, beside
# the sanitizer tests, and runs each for a bounded time). The whole project is compiled with
# -fsanitize=fuzzer-no-link (coverage) plus ASan+UBSan when MATGRAPH_BUILD_FUZZ is on; each target adds the
# libFuzzer driver.
file(GLOB _targets CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp")
foreach(_src ${_targets})
  get_filename_component(_name ${_src} NAME_WE)
  add_executable(${_name} ${_src})
  target_link_libraries(${_name} PRIVATE matgraph_nodes)
  target_compile_options(${_name} PRIVATE -fsanitize=fuzzer)
  target_link_options(${_name} PRIVATE -fsanitize=fuzzer)
endforeach()
