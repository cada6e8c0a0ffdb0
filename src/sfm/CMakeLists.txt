mvr_module(sfm DEPS mvr::core mvr::io mvr::estimators mvr::eval
           PRIVATE_DEPS Ceres::ceres opengv nlohmann_json::nlohmann_json)
if(MVR_WITH_METIS)
  # By path rather than METIS::METIS: the installed package's link interface then needs no
  # imported target of its own for it.
  target_include_directories(mvr_sfm PRIVATE ${METIS_INCLUDE_DIR})
  target_link_libraries(mvr_sfm PRIVATE ${METIS_LIBRARY})
  set_source_files_properties(view_graph_partition.cpp PROPERTIES COMPILE_DEFINITIONS
                              MVR_WITH_METIS=1)
endif()
