add_executable(dem_tests test_packing.cc test_laws.cc test_ucs.cc)
target_link_libraries(dem_tests PRIVATE demfem_dem GTest::gtest_main)
target_compile_options(dem_tests PRIVATE ${DEMFEM_WARNINGS})
gtest_discover_tests(dem_tests DISCOVERY_TIMEOUT 60)
