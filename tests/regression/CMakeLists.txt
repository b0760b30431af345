# Golden-number regression of small scenes (DEM explicit and static, exact cells, FEM).
if(TARGET demfem_power AND DEMFEM_WITH_FEM)
  add_test(NAME regression.golden_figures
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_golden.py
                   $<TARGET_FILE:demfem>)
  set_tests_properties(regression.golden_figures PROPERTIES TIMEOUT 300)
endif()
