mvr_test(estimators_test LABELS unit DEPS mvr::estimators SOURCES ransac_test.cpp similarity_test.cpp
         essential_matrix_test.cpp triangulation_test.cpp absolute_pose_test.cpp)
mvr_test(two_view_estimators_test LABELS unit DEPS mvr::estimators
         SOURCES fundamental_matrix_test.cpp homography_matrix_test.cpp)
