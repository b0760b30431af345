# The DEM library. Must not depend on deal.II or CGAL.
add_library(demfem_dem STATIC packing.cc bonds.cc random_packing.cc area_models.cc ucs_model.cc explicit_solver.cc measure.cc)
target_include_directories(demfem_dem PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_options(demfem_dem PRIVATE ${DEMFEM_WARNINGS})
if(OpenMP_CXX_FOUND)
  target_link_libraries(demfem_dem PUBLIC OpenMP::OpenMP_CXX)
endif()
target_link_libraries(demfem_dem PUBLIC Eigen3::Eigen)

# HDF5/XDMF input-output, kept apart so that the law and solver tests do not link HDF5.
add_library(demfem_dem_io STATIC io.cc)
target_link_libraries(demfem_dem_io PUBLIC demfem_dem demfem_h5 demfem_common)
target_compile_options(demfem_dem_io PRIVATE ${DEMFEM_WARNINGS})
