# ---- demfem_compare: DEM against FEM at the sphere centres (no deal.II, no CGAL). ----
add_library(demfem_compare STATIC field_comparison.cc wave_signals.cc)
target_include_directories(demfem_compare PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(demfem_compare PUBLIC demfem_dem demfem_common PRIVATE demfem_h5)
target_compile_options(demfem_compare PRIVATE ${DEMFEM_WARNINGS})

# ---- demfem_power: exact power-diagram areas (CGAL). Owner: power-diagram engineer. ----
if(NOT DEMFEM_WITH_CGAL)
  return()
endif()
find_package(CGAL REQUIRED)
add_library(demfem_power STATIC power_diagram.cc power_diagram_io.cc)
target_include_directories(demfem_power PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
# CGAL stays PRIVATE: power_diagram.h does not include it. Its headers come in as SYSTEM
# (imported target), so DEMFEM_WARNINGS apply to our code only. CGAL_NDEBUG drops CGAL's
# internal assertions (pre/postconditions on every predicate call) in Release: the build checks
# its own invariants (volume, wall area, boundedness) instead.
target_link_libraries(demfem_power PUBLIC demfem_common PRIVATE CGAL::CGAL demfem_h5)
target_compile_options(demfem_power PRIVATE ${DEMFEM_WARNINGS})
target_compile_definitions(demfem_power PRIVATE $<$<CONFIG:Release>:CGAL_NDEBUG>)
# ---- end demfem_power ----
