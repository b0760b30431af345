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
