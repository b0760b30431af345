# The DEM library. Must not depend on deal.II or CGAL.
add_library(demfem_dem STATIC packing.cc bonds.cc random_packing.cc rattlers.cc area_models.cc ucs_model.cc bond_kernel.cc arnoldi.cc explicit_solver.cc stability.cc static_solver.cc multigrid.cc ml_solver.cc measure.cc wave_solver.cc partition.cc)
target_include_directories(demfem_dem PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_options(demfem_dem PRIVATE ${DEMFEM_WARNINGS})
# The bond kernel runs its law across SIMD lanes and must give the bits of the scalar law: no
# a * b + c may become a fused multiply-add (rounded once), whatever the target; and √ must not
# branch to set errno (it never sees a negative argument), or the lanes' loop does not vectorise.
set_source_files_properties(bond_kernel.cc PROPERTIES COMPILE_OPTIONS
                            "-ffp-contract=off;-fno-math-errno")
if(OpenMP_CXX_FOUND)
  target_link_libraries(demfem_dem PUBLIC OpenMP::OpenMP_CXX)
endif()
target_link_libraries(demfem_dem PUBLIC Eigen3::Eigen)
# The static solver factors the spring stiffness once: CHOLMOD's supernodal Cholesky (SuiteSparse)
# is one to two orders faster than Eigen's simplicial LDLT on 3D networks; fall back to Eigen.
find_path(CHOLMOD_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse)
find_library(CHOLMOD_LIBRARY cholmod)
if(CHOLMOD_INCLUDE_DIR AND CHOLMOD_LIBRARY)
  target_include_directories(demfem_dem PRIVATE ${CHOLMOD_INCLUDE_DIR})
  target_link_libraries(demfem_dem PRIVATE ${CHOLMOD_LIBRARY})
  target_compile_definitions(demfem_dem PRIVATE DEMFEM_HAVE_CHOLMOD)
else()
  message(STATUS "CHOLMOD not found: the static DEM solver uses Eigen's simplicial LDLT")
endif()

# Trilinos ML (the Debian packages the FEM links through deal.II) for the spring solver "ml":
# optional; without it that choice is refused. The headers come in as SYSTEM (they warn).
# DEMFEM_WITH_ML=OFF builds as if it were absent.
find_path(DEMFEM_TRILINOS_INCLUDE ml_MultiLevelPreconditioner.h PATH_SUFFIXES trilinos)
set(DEMFEM_TRILINOS_LIBS "")
foreach(lib trilinos_ml trilinos_epetra trilinos_epetraext trilinos_teuchosparameterlist
            trilinos_teuchoscomm trilinos_teuchoscore)
  find_library(DEMFEM_LIB_${lib} ${lib})
  list(APPEND DEMFEM_TRILINOS_LIBS ${DEMFEM_LIB_${lib}})
endforeach()
if(DEMFEM_WITH_ML AND DEMFEM_TRILINOS_INCLUDE AND NOT "${DEMFEM_TRILINOS_LIBS}" MATCHES "NOTFOUND")
  set(DEMFEM_HAVE_TRILINOS_ML ON CACHE INTERNAL "")
  target_include_directories(demfem_dem SYSTEM PRIVATE ${DEMFEM_TRILINOS_INCLUDE})
  target_link_libraries(demfem_dem PRIVATE ${DEMFEM_TRILINOS_LIBS} MPI::MPI_C)
  target_compile_definitions(demfem_dem PRIVATE DEMFEM_HAVE_TRILINOS_ML)
  message(STATUS "Trilinos ML found: the static solver offers the spring solver \"ml\"")
else()
  set(DEMFEM_HAVE_TRILINOS_ML OFF CACHE INTERNAL "")
  message(STATUS "Trilinos ML not found: the spring solver \"ml\" is refused")
endif()

# HDF5/XDMF input-output, kept apart so that the law and solver tests do not link HDF5.
add_library(demfem_dem_io STATIC io.cc packing_import.cc)
target_link_libraries(demfem_dem_io PUBLIC demfem_dem demfem_h5 demfem_common)
target_compile_options(demfem_dem_io PRIVATE ${DEMFEM_WARNINGS})

# The distributed explicit solver (docs/distributed.md): ghost exchange through Trilinos Epetra
# maps and importers over MPI. Optional: without Epetra a run on several ranks runs the DEM whole
# on every rank, as before.
find_path(DEMFEM_EPETRA_INCLUDE Epetra_Import.h PATH_SUFFIXES trilinos)
find_library(DEMFEM_EPETRA_LIB NAMES trilinos_epetra epetra)
find_package(MPI COMPONENTS CXX)
if(DEMFEM_EPETRA_INCLUDE AND DEMFEM_EPETRA_LIB AND MPI_CXX_FOUND)
  add_library(demfem_dem_mpi STATIC distributed_explicit.cc)
  target_include_directories(demfem_dem_mpi SYSTEM PUBLIC ${DEMFEM_EPETRA_INCLUDE})
  target_link_libraries(demfem_dem_mpi PUBLIC demfem_dem ${DEMFEM_EPETRA_LIB} MPI::MPI_CXX)
  target_compile_options(demfem_dem_mpi PRIVATE ${DEMFEM_WARNINGS})
  target_compile_definitions(demfem_dem_mpi PUBLIC DEMFEM_HAVE_DISTRIBUTED_DEM)
else()
  message(STATUS "Trilinos Epetra not found: the DEM runs whole on every MPI rank")
endif()
