add_executable(dem_tests test_packing.cc test_laws.cc test_ucs.cc test_static.cc test_multigrid.cc test_readings.cc
                         test_wall_bonds.cc test_rattlers.cc test_waves.cc test_kernel.cc test_partition.cc
                         ${PROJECT_SOURCE_DIR}/bench/dem/baseline_kernel.cc)
target_link_libraries(dem_tests PRIVATE demfem_dem GTest::gtest_main)
target_compile_options(dem_tests PRIVATE ${DEMFEM_WARNINGS})
gtest_discover_tests(dem_tests DISCOVERY_TIMEOUT 60)

add_executable(dem_io_tests test_io.cc test_packing_import.cc)
target_link_libraries(dem_io_tests PRIVATE demfem_dem_io GTest::gtest_main)
target_compile_options(dem_io_tests PRIVATE ${DEMFEM_WARNINGS})
gtest_discover_tests(dem_io_tests DISCOVERY_TIMEOUT 60)

# ML's spring solves across the ranks (dem/ml_solver.h), run under mpirun on 2 and 3 ranks.
find_program(DEMFEM_TEST_MPIRUN NAMES mpirun mpiexec)
find_package(MPI COMPONENTS C)
if(DEMFEM_HAVE_TRILINOS_ML AND DEMFEM_TEST_MPIRUN AND MPI_C_FOUND)
  add_executable(dem_mpi_tests test_ml_ranks.cc)
  target_link_libraries(dem_mpi_tests PRIVATE demfem_dem GTest::gtest MPI::MPI_C)
  target_compile_options(dem_mpi_tests PRIVATE ${DEMFEM_WARNINGS})
  foreach(ranks 2 3)
    add_test(NAME SpringMlRanks.on_${ranks}_ranks
             COMMAND ${DEMFEM_TEST_MPIRUN} --allow-run-as-root --oversubscribe -np ${ranks}
                     $<TARGET_FILE:dem_mpi_tests>)
    set_tests_properties(SpringMlRanks.on_${ranks}_ranks PROPERTIES ENVIRONMENT OMP_NUM_THREADS=1)
  endforeach()
endif()
