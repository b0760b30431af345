add_executable(demfem demfem.cc)
target_link_libraries(demfem PRIVATE demfem_dem demfem_common demfem_h5)
target_compile_options(demfem PRIVATE ${DEMFEM_WARNINGS})
# build/demfem, as the README says
set_target_properties(demfem PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
