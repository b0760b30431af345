# The continuum reference (deal.II). Depends on common/ only.
find_package(deal.II 9.4 REQUIRED HINTS ${DEAL_II_DIR} /usr/share/cmake/deal.II)
# deal.II's config defines its imported targets only on request; they are directory-scoped, so
# make them global for tests/fem and bench/fem.
if(NOT TARGET ${DEAL_II_TARGET_RELEASE})
  include(${DEAL_II_TARGET_CONFIG})
endif()
set_target_properties(${DEAL_II_TARGET_RELEASE} PROPERTIES IMPORTED_GLOBAL TRUE)

# Parameter parsing (and the wave bar's analytic half) has no deal.II in it, so it is its own
# small library: apps/ can validate a scene's `fem` section without pulling the solver in.
add_library(demfem_fem_parameters STATIC parameters.cc wave_parameters.cc)
target_include_directories(demfem_fem_parameters PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(demfem_fem_parameters PUBLIC demfem_common nlohmann_json::nlohmann_json)
target_compile_options(demfem_fem_parameters PRIVATE ${DEMFEM_WARNINGS})

# ucs_gmg.cc (the matrix-free multigrid solver) is separate so that the two compile in parallel;
# wave_fem.cc is the elastodynamic bar (issue 18).
add_library(demfem_fem STATIC ucs_fem.cc ucs_gmg.cc wave_fem.cc)
target_include_directories(demfem_fem PUBLIC ${PROJECT_SOURCE_DIR})
# deal.II's own flags and libraries; its headers (and Trilinos') as SYSTEM so they do not warn.
# Always the optimised library: the debug one (deal.ii.g) is ten times slower and its assertions
# are not what a Debug build of demfem is for.
target_link_libraries(demfem_fem PUBLIC ${DEAL_II_TARGET_RELEASE} demfem_fem_parameters
                                        demfem_common demfem_h5 MPI::MPI_C)
target_include_directories(demfem_fem SYSTEM PRIVATE ${DEAL_II_INCLUDE_DIRS})
# For the few other deal.II users (the tests' MPI_InitFinalize main, the benchmark).
add_library(demfem_dealii_headers INTERFACE)
target_include_directories(demfem_dealii_headers SYSTEM INTERFACE ${DEAL_II_INCLUDE_DIRS})
target_link_libraries(demfem_dealii_headers INTERFACE ${DEAL_II_TARGET_RELEASE})
set_target_properties(demfem_fem PROPERTIES CXX_STANDARD 17 CXX_STANDARD_REQUIRED ON)
target_compile_options(demfem_fem PRIVATE ${DEMFEM_WARNINGS})

# The convergence / locking study behind reports/fem-study.md.
add_executable(fem_study fem_study.cc)
target_link_libraries(fem_study PRIVATE demfem_fem demfem_dealii_headers)
target_compile_options(fem_study PRIVATE ${DEMFEM_WARNINGS})
