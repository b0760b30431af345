# The continuum reference's tests: small meshes, seconds each. The same binary runs serially
# (discovered test by test) and once on two ranks through mpirun (CI runs as root).
# Only when the FEM (deal.II) stage was configured.
if(TARGET demfem_fem)
  add_executable(fem_tests test_main.cc test_ucs_fem.cc test_parameters.cc test_wave_fem.cc)
  target_link_libraries(fem_tests PRIVATE demfem_fem demfem_dealii_headers demfem_h5 GTest::gtest)
  target_compile_options(fem_tests PRIVATE ${DEMFEM_WARNINGS})
  gtest_discover_tests(fem_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS fem)

  find_program(DEMFEM_MPIEXEC NAMES mpirun mpiexec)
  if(DEMFEM_MPIEXEC)
    add_test(NAME fem_tests_two_ranks
             COMMAND ${DEMFEM_MPIEXEC} --allow-run-as-root --oversubscribe -np 2
                     $<TARGET_FILE:fem_tests>)
    set_tests_properties(fem_tests_two_ranks PROPERTIES LABELS "fem;mpi" PROCESSORS 2 TIMEOUT 120)
  endif()
endif()
