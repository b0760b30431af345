# The demfem executable joins the stages; it is the only place where dem/, fem/ and compare/ meet.
find_package(CLI11 REQUIRED)
execute_process(COMMAND git rev-parse --short=12 HEAD WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
                OUTPUT_VARIABLE DEMFEM_GIT_COMMIT OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(NOT DEMFEM_GIT_COMMIT)
  set(DEMFEM_GIT_COMMIT unknown)
endif()

add_library(demfem_pipeline STATIC pipeline.cc mpi_session.cc)
target_include_directories(demfem_pipeline PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(demfem_pipeline PUBLIC demfem_dem_io demfem_dem demfem_common demfem_h5 MPI::MPI_C)
target_compile_definitions(demfem_pipeline PRIVATE DEMFEM_GIT_COMMIT="${DEMFEM_GIT_COMMIT}")
target_compile_options(demfem_pipeline PRIVATE ${DEMFEM_WARNINGS})
if(TARGET demfem_fem)
  find_package(deal.II 9.4 REQUIRED HINTS ${DEAL_II_DIR} /usr/share/cmake/deal.II)
  target_link_libraries(demfem_pipeline PUBLIC demfem_fem)
  target_compile_definitions(demfem_pipeline PUBLIC DEMFEM_HAVE_FEM)
  target_include_directories(demfem_pipeline SYSTEM PRIVATE ${DEAL_II_INCLUDE_DIRS})
endif()
if(TARGET demfem_power)
  target_link_libraries(demfem_pipeline PUBLIC demfem_power)
  target_compile_definitions(demfem_pipeline PUBLIC DEMFEM_HAVE_CGAL)
endif()

add_executable(demfem demfem.cc)
target_link_libraries(demfem PRIVATE demfem_pipeline CLI11::CLI11)
target_compile_options(demfem PRIVATE ${DEMFEM_WARNINGS})
# build/demfem, as the README says
set_target_properties(demfem PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
