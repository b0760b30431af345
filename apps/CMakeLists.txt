# The demfem executable joins the stages; it is the only place where dem/, fem/ and compare/ meet.
find_package(CLI11 REQUIRED)
# The commit in every summary.json: looked up at each build, so a rebuilt binary never reports
# the commit it was configured at.
set(DEMFEM_COMMIT_SOURCE ${CMAKE_CURRENT_BINARY_DIR}/commit_id.cc)
add_custom_target(demfem_commit_id
                  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
                          -DOUTPUT=${DEMFEM_COMMIT_SOURCE} -P ${CMAKE_CURRENT_SOURCE_DIR}/commit_id.cmake
                  BYPRODUCTS ${DEMFEM_COMMIT_SOURCE}
                  COMMENT "" VERBATIM)

add_library(demfem_pipeline STATIC pipeline.cc wave_stage.cc sweep.cc sweep_queue.cc case_process.cc verdict.cc foreign_compare.cc mpi_session.cc cost_estimate.cc ${DEMFEM_COMMIT_SOURCE})
add_dependencies(demfem_pipeline demfem_commit_id)
target_include_directories(demfem_pipeline PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(demfem_pipeline PUBLIC demfem_compare demfem_dem_io demfem_dem demfem_common demfem_h5 MPI::MPI_C)
target_compile_options(demfem_pipeline PRIVATE ${DEMFEM_WARNINGS})
if(TARGET demfem_fem)
  find_package(deal.II 9.4 REQUIRED HINTS ${DEAL_II_DIR} /usr/share/cmake/deal.II)
  target_link_libraries(demfem_pipeline PUBLIC demfem_fem)
  target_compile_definitions(demfem_pipeline PUBLIC DEMFEM_HAVE_FEM)
  target_include_directories(demfem_pipeline SYSTEM PRIVATE ${DEAL_II_INCLUDE_DIRS})
endif()
if(TARGET demfem_dem_mpi)
  target_link_libraries(demfem_pipeline PUBLIC demfem_dem_mpi)
endif()
if(TARGET demfem_power)
  target_link_libraries(demfem_pipeline PUBLIC demfem_power)
  target_compile_definitions(demfem_pipeline PUBLIC DEMFEM_HAVE_CGAL)
endif()

add_executable(demfem demfem.cc)
target_link_libraries(demfem PRIVATE demfem_pipeline CLI11::CLI11)
target_compile_options(demfem PRIVATE ${DEMFEM_WARNINGS})
target_compile_definitions(demfem PRIVATE DEMFEM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# build/demfem, as the README says
set_target_properties(demfem PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
