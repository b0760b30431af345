# libFuzzer targets (clang only): configure with scripts/fuzz, which sets the sanitizer flags.
foreach(target fuzz_scene fuzz_packing fuzz_packing_bytes)
  add_executable(${target} ${target}.cc)
  target_compile_options(${target} PRIVATE -fsanitize=fuzzer)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
endforeach()
target_link_libraries(fuzz_scene PRIVATE demfem_common)
target_link_libraries(fuzz_packing PRIVATE demfem_dem_io demfem_dem)
target_link_libraries(fuzz_packing_bytes PRIVATE demfem_dem_io)
