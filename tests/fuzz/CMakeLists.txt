# libFuzzer targets (-DSQGRASP_FUZZ=ON with clang-14): one per reader of untrusted input.
# tools/fuzz/run_fuzz runs each for a bounded time on its committed seed corpus
# (corpus/<target>/) with its dictionary (<target>.dict when there is one).
function(sqgrasp_fuzz name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE ${ARGN})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer-no-link)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
endfunction()

sqgrasp_fuzz(fuzz_pcd sqgrasp_io)
sqgrasp_fuzz(fuzz_config sqgrasp_config)
sqgrasp_fuzz(fuzz_canopen sqgrasp_hal_sim sqgrasp_hal_udp sqgrasp_hal)
sqgrasp_fuzz(fuzz_capture sqgrasp_capture)
add_custom_target(fuzz_targets DEPENDS fuzz_pcd fuzz_config fuzz_canopen fuzz_capture)
