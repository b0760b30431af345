if(benchmark_FOUND)
  add_executable(bench_dem bench_dem.cc baseline_kernel.cc)
  target_link_libraries(bench_dem PRIVATE demfem_dem benchmark::benchmark)
  target_compile_options(bench_dem PRIVATE ${DEMFEM_WARNINGS})
endif()

# Ghosts and neighbour parts of the Morton partition, for the scaling model (no MPI needed).
add_executable(partition_stats partition_stats.cc)
target_link_libraries(partition_stats PRIVATE demfem_dem)
target_compile_options(partition_stats PRIVATE ${DEMFEM_WARNINGS})

add_executable(kernel_ab kernel_ab.cc baseline_kernel.cc chunked_kernel.cc)
target_link_libraries(kernel_ab PRIVATE demfem_dem)
target_compile_options(kernel_ab PRIVATE ${DEMFEM_WARNINGS})

# Not a Google Benchmark: one solver and one size a process (its own peak memory), driven by
# bench/spring_solvers.py.
add_executable(bench_spring_solvers spring_solvers.cc)
target_link_libraries(bench_spring_solvers PRIVATE demfem_dem)
target_compile_options(bench_spring_solvers PRIVATE ${DEMFEM_WARNINGS})
