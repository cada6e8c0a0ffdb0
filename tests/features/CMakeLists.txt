mvr_test(features_test LABELS unit DEPS mvr::features mvr::eval mvr::io
         SOURCES extraction_test.cpp feature_metrics_test.cpp batch_test.cpp)
mvr_test(features_colmap_test LABELS colmap DEPS mvr::features mvr::io
         SOURCES colmap_import_test.cpp)
