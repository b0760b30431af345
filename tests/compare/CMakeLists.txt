# Tests of the exact power-diagram areas (compare/). Only when demfem_power was configured.
if(TARGET demfem_power)
  add_executable(compare_tests test_power_diagram.cc)
  target_link_libraries(compare_tests PRIVATE demfem_power demfem_dem GTest::gtest_main)
  target_compile_options(compare_tests PRIVATE ${DEMFEM_WARNINGS})
  gtest_discover_tests(compare_tests DISCOVERY_TIMEOUT 60)
endif()
