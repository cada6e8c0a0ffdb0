mvr_test(hull_test LABELS unit DEPS mvr::hull mvr::eval mvr::io
         SOURCES visual_hull_test.cpp marching_cubes_test.cpp mesh_metrics_test.cpp
                 silhouette_test.cpp)
