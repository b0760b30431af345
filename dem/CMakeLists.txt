# The DEM library. Must not depend on deal.II or CGAL.
add_library(demfem_dem STATIC packing.cc bonds.cc random_packing.cc)
target_include_directories(demfem_dem PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_options(demfem_dem PRIVATE ${DEMFEM_WARNINGS})
if(OpenMP_CXX_FOUND)
  target_link_libraries(demfem_dem PUBLIC OpenMP::OpenMP_CXX)
endif()
