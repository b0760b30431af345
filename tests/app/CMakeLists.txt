# End-to-end tests of the demfem executable: bad input, outputs read by a real reader.
set(DEMFEM_EXE $<TARGET_FILE:demfem>)
set(PY /usr/bin/python3)
# What this build holds, for the checks that need an optional stage (a build without deal.II or
# CGAL, as scripts/sanitize makes, skips those cases by name and says so).
set(DEMFEM_BUILT_WITH "")
if(TARGET demfem_fem)
  list(APPEND DEMFEM_BUILT_WITH fem)
endif()
if(TARGET demfem_power)
  list(APPEND DEMFEM_BUILT_WITH cgal)
endif()
if(DEMFEM_HAVE_TRILINOS_ML)
  list(APPEND DEMFEM_BUILT_WITH ml)
endif()
string(REPLACE ";" "," DEMFEM_BUILT_WITH "${DEMFEM_BUILT_WITH}")

add_test(NAME app.bad_input_corpus
         COMMAND ${PY} ${CMAKE_CURRENT_SOURCE_DIR}/check_bad_input.py ${DEMFEM_EXE}
                 ${CMAKE_CURRENT_SOURCE_DIR}/bad)
add_test(NAME app.small_run_outputs
         COMMAND ${PY} ${CMAKE_CURRENT_SOURCE_DIR}/check_outputs.py ${DEMFEM_EXE}
                 ${CMAKE_CURRENT_SOURCE_DIR}/small_staggered.json ${CMAKE_CURRENT_BINARY_DIR}/run)
add_test(NAME app.static_ml_choice
         COMMAND ${PY} ${CMAKE_CURRENT_SOURCE_DIR}/check_ml_choice.py ${DEMFEM_EXE}
                 ${CMAKE_CURRENT_BINARY_DIR}/ml_choice)
set_tests_properties(app.static_ml_choice PROPERTIES
                     ENVIRONMENT "DEMFEM_BUILT_WITH=${DEMFEM_BUILT_WITH}")
set_tests_properties(app.bad_input_corpus app.small_run_outputs PROPERTIES TIMEOUT 300)
if(TARGET demfem_fem)
  add_test(NAME app.compare_stage
           COMMAND ${PY} ${CMAKE_CURRENT_SOURCE_DIR}/check_compare.py ${DEMFEM_EXE}
                   ${CMAKE_CURRENT_SOURCE_DIR}/small_staggered_fem.json
                   ${CMAKE_CURRENT_BINARY_DIR}/compare)
  add_test(NAME app.report_renders_in_chromium
           COMMAND ${PY} ${CMAKE_CURRENT_SOURCE_DIR}/check_report.py ${DEMFEM_EXE}
                   ${PROJECT_SOURCE_DIR}/scripts/check-report-browser
                   ${CMAKE_CURRENT_SOURCE_DIR}/small_staggered_fem.json
                   ${CMAKE_CURRENT_SOURCE_DIR}/unstable_nu05.json ${CMAKE_CURRENT_BINARY_DIR}/report)
  add_test(NAME app.foreign_compare
           COMMAND ${PY} ${CMAKE_CURRENT_SOURCE_DIR}/check_foreign_compare.py ${DEMFEM_EXE}
                   ${CMAKE_CURRENT_SOURCE_DIR}/small_staggered_fem.json
                   ${CMAKE_CURRENT_BINARY_DIR}/foreign)
  set_tests_properties(app.compare_stage app.report_renders_in_chromium app.foreign_compare
                       PROPERTIES TIMEOUT 180)
endif()
add_test(NAME app.unstable_is_reported
         COMMAND ${PY} ${CMAKE_CURRENT_SOURCE_DIR}/check_unstable.py ${DEMFEM_EXE}
                 ${CMAKE_CURRENT_SOURCE_DIR}/unstable_nu05.json ${CMAKE_CURRENT_BINARY_DIR}/unstable)
add_test(NAME app.spectrum_predicts_the_blowup
         COMMAND ${PY} ${CMAKE_CURRENT_SOURCE_DIR}/check_spectrum.py ${DEMFEM_EXE}
                 ${PROJECT_SOURCE_DIR}/scenes/studies/staggered_nu50_spectrum.json
                 ${CMAKE_CURRENT_BINARY_DIR}/spectrum)
set_tests_properties(app.spectrum_predicts_the_blowup PROPERTIES TIMEOUT 120)
add_test(NAME app.sweep
         COMMAND ${PY} ${CMAKE_CURRENT_SOURCE_DIR}/check_sweep.py ${DEMFEM_EXE}
                 ${CMAKE_CURRENT_SOURCE_DIR}/small_staggered.json ${CMAKE_CURRENT_BINARY_DIR}/sweep
                 ${PROJECT_SOURCE_DIR}/scripts/check-report-browser)
set_tests_properties(app.sweep PROPERTIES TIMEOUT 120)
# The sweep on two ranks (CI runs as root): the same rows as one rank, a failing and a killed case
# as rows, an interrupted sweep leaves nothing.
find_program(DEMFEM_MPIRUN NAMES mpirun mpiexec)
if(DEMFEM_MPIRUN)
  add_test(NAME app.sweep_ranks
           COMMAND ${PY} ${CMAKE_CURRENT_SOURCE_DIR}/check_sweep_ranks.py ${DEMFEM_EXE}
                   ${CMAKE_CURRENT_SOURCE_DIR}/small_staggered.json
                   ${CMAKE_CURRENT_SOURCE_DIR}/kill_staggered.json
                   ${CMAKE_CURRENT_SOURCE_DIR}/bad_packings/two_pieces.h5
                   ${CMAKE_CURRENT_BINARY_DIR}/sweep_ranks ${DEMFEM_MPIRUN})
  set_tests_properties(app.sweep_ranks PROPERTIES TIMEOUT 180 PROCESSORS 2 LABELS mpi
                       ENVIRONMENT "DEMFEM_BUILT_WITH=${DEMFEM_BUILT_WITH}")
endif()
# The explicit DEM distributed over 2 and 3 ranks: the serial figures and the serial dem.h5, bit
# for bit (docs/distributed.md).
if(DEMFEM_MPIRUN AND TARGET demfem_dem_mpi)
  add_test(NAME app.distributed_dem
           COMMAND ${PY} ${CMAKE_CURRENT_SOURCE_DIR}/check_distributed.py ${DEMFEM_EXE}
                   ${CMAKE_CURRENT_BINARY_DIR}/distributed ${DEMFEM_MPIRUN})
  set_tests_properties(app.distributed_dem PROPERTIES TIMEOUT 900 PROCESSORS 2 LABELS mpi
                       ENVIRONMENT "DEMFEM_BUILT_WITH=${DEMFEM_BUILT_WITH}")
endif()
add_test(NAME app.help COMMAND ${DEMFEM_EXE} --help)
set_tests_properties(app.unstable_is_reported app.help PROPERTIES TIMEOUT 120)
if(TARGET demfem_power)
  add_test(NAME app.random_exact_cells
           COMMAND ${PY} ${CMAKE_CURRENT_SOURCE_DIR}/check_random_exact_cells.py ${DEMFEM_EXE}
                   ${CMAKE_CURRENT_SOURCE_DIR}/small_random_exact_cells.json
                   ${CMAKE_CURRENT_BINARY_DIR}/random_exact)
  set_tests_properties(app.random_exact_cells PROPERTIES TIMEOUT 120)
endif()
add_test(NAME app.imported_packings
         COMMAND ${PY} ${CMAKE_CURRENT_SOURCE_DIR}/check_imported_packings.py ${DEMFEM_EXE}
                 ${CMAKE_CURRENT_BINARY_DIR}/imported)
set_tests_properties(app.imported_packings PROPERTIES TIMEOUT 120
                     ENVIRONMENT "DEMFEM_BUILT_WITH=${DEMFEM_BUILT_WITH}")
add_test(NAME app.waves
         COMMAND ${PY} ${CMAKE_CURRENT_SOURCE_DIR}/check_waves.py ${DEMFEM_EXE}
                 ${CMAKE_CURRENT_BINARY_DIR}/waves)
set_tests_properties(app.waves PROPERTIES TIMEOUT 180
                     ENVIRONMENT "DEMFEM_BUILT_WITH=${DEMFEM_BUILT_WITH}")
add_test(NAME app.verdict
         COMMAND ${PY} ${CMAKE_CURRENT_SOURCE_DIR}/check_verdict.py ${DEMFEM_EXE}
                 ${CMAKE_CURRENT_BINARY_DIR}/verdict)
set_tests_properties(app.verdict PROPERTIES TIMEOUT 120)
add_test(NAME app.kill_leaves_no_partial_output
         COMMAND ${PY} ${CMAKE_CURRENT_SOURCE_DIR}/check_kill.py ${DEMFEM_EXE}
                 ${CMAKE_CURRENT_SOURCE_DIR}/kill_staggered.json)
set_tests_properties(app.kill_leaves_no_partial_output PROPERTIES TIMEOUT 300)
add_test(NAME app.interrupt_and_resume_bitwise
         COMMAND ${PY} ${CMAKE_CURRENT_SOURCE_DIR}/check_resume.py ${DEMFEM_EXE}
                 ${CMAKE_CURRENT_SOURCE_DIR}/kill_staggered.json)
set_tests_properties(app.interrupt_and_resume_bitwise PROPERTIES TIMEOUT 300)
add_test(NAME app.output_never_destroys_user_files
         COMMAND ${PY} ${CMAKE_CURRENT_SOURCE_DIR}/check_output_safety.py ${DEMFEM_EXE}
                 ${CMAKE_CURRENT_SOURCE_DIR}/small_staggered.json)
add_test(NAME app.kill_beside_user_files
         COMMAND ${PY} ${CMAKE_CURRENT_SOURCE_DIR}/check_kill_user_files.py ${DEMFEM_EXE}
                 ${CMAKE_CURRENT_SOURCE_DIR}/kill_staggered.json)
set_tests_properties(app.output_never_destroys_user_files app.kill_beside_user_files
                     PROPERTIES TIMEOUT 300)
add_test(NAME app.checkpoint_tamper_refused
         COMMAND ${PY} ${CMAKE_CURRENT_SOURCE_DIR}/check_checkpoint_tamper.py ${DEMFEM_EXE}
                 ${CMAKE_CURRENT_SOURCE_DIR}/kill_staggered.json)
set_tests_properties(app.checkpoint_tamper_refused PROPERTIES TIMEOUT 300)
add_test(NAME app.hostile_input_classes
         COMMAND ${PY} ${CMAKE_CURRENT_SOURCE_DIR}/check_hostile_input.py ${DEMFEM_EXE})
set_tests_properties(app.hostile_input_classes PROPERTIES TIMEOUT 300
                     ENVIRONMENT "DEMFEM_BUILT_WITH=${DEMFEM_BUILT_WITH}")
if(TARGET demfem_fem AND TARGET demfem_power)
  add_test(NAME app.interrupt_every_stage
           COMMAND ${PY} ${CMAKE_CURRENT_SOURCE_DIR}/check_interrupt_stages.py ${DEMFEM_EXE}
                   ${CMAKE_CURRENT_SOURCE_DIR}/small_staggered.json)
  set_tests_properties(app.interrupt_every_stage PROPERTIES TIMEOUT 300)
endif()
