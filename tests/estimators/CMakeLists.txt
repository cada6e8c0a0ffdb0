mvr_test(estimators_test LABELS unit DEPS mvr::estimators SOURCES ransac_test.cpp similarity_test.cpp
         essential_matrix_test.cpp triangulation_test.cpp absolute_pose_test.cpp)
mvr_test(two_view_estimators_test LABELS unit DEPS mvr::estimators
         SOURCES fundamental_matrix_test.cpp homography_matrix_test.cpp)
# The refinement costs are internal headers of the module (src/estimators); TinySolver's come from
# Ceres.
target_include_directories(estimators_test PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(estimators_test PRIVATE Ceres::ceres)
target_include_directories(two_view_estimators_test PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(two_view_estimators_test PRIVATE Ceres::ceres)
