# mvr_pcl: PCL's include dirs, libraries and definitions (from find_package(PCL), which must have
# run) as one imported interface target. Used by the build (mvr_import_pcl) and by the installed
# package config (mvreconConfig.cmake), which is why it only reads PCL's variables.
if(NOT TARGET mvr_pcl)
  add_library(mvr_pcl INTERFACE IMPORTED GLOBAL)
  target_include_directories(mvr_pcl SYSTEM INTERFACE ${PCL_INCLUDE_DIRS})
  target_link_libraries(mvr_pcl INTERFACE ${PCL_LIBRARIES})
  target_compile_definitions(mvr_pcl INTERFACE ${PCL_DEFINITIONS})
endif()
