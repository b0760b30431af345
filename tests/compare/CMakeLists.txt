# Tests of compare/: the field comparison always, the exact power-diagram areas when demfem_power
# was configured.
add_executable(field_comparison_tests test_field_comparison.cc test_wave_signals.cc)
target_link_libraries(field_comparison_tests PRIVATE demfem_compare GTest::gtest_main)
target_compile_options(field_comparison_tests PRIVATE ${DEMFEM_WARNINGS})
gtest_discover_tests(field_comparison_tests DISCOVERY_TIMEOUT 60)

if(TARGET demfem_power)
  add_executable(compare_tests test_power_diagram.cc)
  target_link_libraries(compare_tests PRIVATE demfem_power demfem_dem GTest::gtest_main)
  target_compile_options(compare_tests PRIVATE ${DEMFEM_WARNINGS})
  gtest_discover_tests(compare_tests DISCOVERY_TIMEOUT 60)
endif()
