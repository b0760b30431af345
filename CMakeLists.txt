cmake_minimum_required(VERSION 3.18)
project(demfem LANGUAGES C CXX)

# deal.II 9.4 targets must stay at C++17; the whole project follows.
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(DEMFEM_WITH_FEM "Build the deal.II continuum reference (fem/)" ON)
option(DEMFEM_WITH_CGAL "Build the CGAL exact power-diagram areas (compare/)" ON)
option(DEMFEM_WITH_ML "Offer Trilinos ML as the static DEM spring solver, if found" ON)
option(DEMFEM_TESTS "Build the GoogleTest suite" ON)
option(DEMFEM_BENCH "Build the Google Benchmark programs" ON)
option(DEMFEM_FUZZ "Build the libFuzzer targets (clang; scripts/fuzz)" OFF)
option(DEMFEM_SANITIZE "Build with AddressSanitizer and UBSan" OFF)

# Warnings for our own code only (third-party headers come in as SYSTEM).
set(DEMFEM_WARNINGS -Wall -Wextra)
if(DEMFEM_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# MPI through its C API only: nothing here uses (or links) the OpenMPI C++ bindings.
add_compile_definitions(OMPI_SKIP_MPICXX=1 MPICH_SKIP_MPICXX=1)
find_package(OpenMP)
find_package(nlohmann_json 3 REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)

# HDF5: the OpenMPI build, the one deal.II links. Never the serial libhdf5.
find_package(MPI REQUIRED COMPONENTS C)
find_path(DEMFEM_HDF5_INCLUDE hdf5.h PATHS /usr/include/hdf5/openmpi NO_DEFAULT_PATH REQUIRED)
find_library(DEMFEM_HDF5_LIB NAMES hdf5_openmpi hdf5
             PATHS /usr/lib/x86_64-linux-gnu/hdf5/openmpi /usr/lib/x86_64-linux-gnu
             NO_DEFAULT_PATH REQUIRED)
add_library(demfem_hdf5 INTERFACE)
target_include_directories(demfem_hdf5 SYSTEM INTERFACE ${DEMFEM_HDF5_INCLUDE})
target_link_libraries(demfem_hdf5 INTERFACE ${DEMFEM_HDF5_LIB} MPI::MPI_C)

# Layering (no upward includes): common -> dem -> compare -> apps; fem depends on common only.
add_subdirectory(common)
add_subdirectory(dem)
if(DEMFEM_WITH_FEM AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/fem/CMakeLists.txt)
  add_subdirectory(fem)
endif()
add_subdirectory(compare)  # the field comparison always; the CGAL areas with DEMFEM_WITH_CGAL
add_subdirectory(apps)

if(DEMFEM_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(DEMFEM_BENCH)
  add_subdirectory(bench)
endif()
if(DEMFEM_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
