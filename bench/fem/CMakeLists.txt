# The FEM solve benchmark: a plain MPI program (Google Benchmark's repetition loop does not mix
# with collective, minutes-long solves). Run: mpirun -np 2 fem_bench [coarse_cells refinements].
if(TARGET demfem_fem)
  add_executable(fem_bench fem_bench.cc)
  target_link_libraries(fem_bench PRIVATE demfem_fem demfem_dealii_headers)
  target_compile_options(fem_bench PRIVATE ${DEMFEM_WARNINGS})
endif()
