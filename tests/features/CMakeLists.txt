mvr_test(features_test LABELS unit DEPS mvr::features mvr::eval mvr::io
         SOURCES extraction_test.cpp feature_metrics_test.cpp batch_test.cpp)
# The mvrecon eval-features command end to end (needs the binary).
mvr_test(features_cli_test LABELS unit DEPS mvr::features mvr::io nlohmann_json::nlohmann_json
         SOURCES eval_features_test.cpp)
add_dependencies(features_cli_test mvrecon)
mvr_test(features_colmap_test LABELS colmap DEPS mvr::features mvr::io
         SOURCES colmap_import_test.cpp)
# The same tests on the narrower kernel paths.
mvr_test_isa(features_test avx2 "Features.*")
mvr_test_isa(features_test scalar "Features.*")
