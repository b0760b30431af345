if(benchmark_FOUND)
  add_executable(bench_dem bench_dem.cc legacy_kernel.cc)
  target_link_libraries(bench_dem PRIVATE demfem_dem benchmark::benchmark)
  target_compile_options(bench_dem PRIVATE ${DEMFEM_WARNINGS})
endif()

# Not a Google Benchmark: one solver and one size a process (its own peak memory), driven by
# bench/spring_solvers.py.
add_executable(bench_spring_solvers spring_solvers.cc)
target_link_libraries(bench_spring_solvers PRIVATE demfem_dem)
target_compile_options(bench_spring_solvers PRIVATE ${DEMFEM_WARNINGS})
