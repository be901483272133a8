# Every folder with a CMakeLists.txt under plugins/<kind>/ is one plugin.
foreach(kind plants disturbances predictors controllers)
  file(GLOB entries LIST_DIRECTORIES true ${CMAKE_CURRENT_SOURCE_DIR}/${kind}/*)
  foreach(dir ${entries})
    if(EXISTS ${dir}/CMakeLists.txt)
      add_subdirectory(${dir})
    endif()
  endforeach()
endforeach()
