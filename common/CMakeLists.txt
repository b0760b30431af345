# General utilities shared by every stage: scene parsing, errors, atomic output, HDF5 helpers.
add_library(demfem_common STATIC scene.cc atomic_file.cc json_reader.cc output_dir.cc interrupt.cc strict_json.cc numeric_range.cc)
target_include_directories(demfem_common PUBLIC ${PROJECT_SOURCE_DIR})
find_package(Threads REQUIRED)
target_link_libraries(demfem_common PUBLIC nlohmann_json::nlohmann_json Threads::Threads)
target_compile_options(demfem_common PRIVATE ${DEMFEM_WARNINGS})

add_library(demfem_h5 STATIC h5file.cc)
target_include_directories(demfem_h5 PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(demfem_h5 PUBLIC demfem_hdf5)
target_compile_options(demfem_h5 PRIVATE ${DEMFEM_WARNINGS})
