mvr_test(hull_test LABELS unit DEPS mvr::hull mvr::eval mvr::io
         SOURCES visual_hull_test.cpp marching_cubes_test.cpp mesh_metrics_test.cpp
                 silhouette_test.cpp)
# The mvrecon hull / eval-hull subcommands end to end.
mvr_test(hull_cli_test LABELS unit DEPS mvr::hull mvr::eval mvr::io nlohmann_json::nlohmann_json
         SOURCES hull_cli_test.cpp)
add_dependencies(hull_cli_test mvrecon)
