find_package(GTest REQUIRED)
include(GoogleTest)

# Each stage's tests live in their own folder and register themselves.
foreach(sub dem random fem compare app regression)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${sub}/CMakeLists.txt)
    add_subdirectory(${sub})
  endif()
endforeach()
