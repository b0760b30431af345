# Speed of the exact power-diagram areas on the paper's packings (targets in docs/areas.md).
if(TARGET demfem_power AND benchmark_FOUND)
  add_executable(bench_power_diagram bench_power_diagram.cc)
  target_link_libraries(bench_power_diagram PRIVATE demfem_power demfem_dem benchmark::benchmark)
  target_compile_options(bench_power_diagram PRIVATE ${DEMFEM_WARNINGS})
endif()
