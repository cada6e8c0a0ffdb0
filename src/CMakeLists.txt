# Modules, bottom to top: a module may only depend on modules listed above it.
#   eval holds metrics on plain data (poses, keypoints, matches, disparities, meshes) and sits
#   below the stage modules, so that each stage can evaluate itself with shared metrics.
add_subdirectory(core)        # ids, cameras, poses, reconstruction, logging, progress, threads
add_subdirectory(io)          # COLMAP models, PLY, PFM, images, feature/match files, atomic writes
add_subdirectory(estimators)  # RANSAC driver, minimal solvers, triangulation, alignment
add_subdirectory(synth)       # synthetic scenes and renderer with exact ground truth
add_subdirectory(dist)        # the processes of a run (MPI ranks, or one process without MPI)
add_subdirectory(eval)        # metrics against ground truth
add_subdirectory(features)    # keypoints and descriptors: sift, harris, opencv-sift
add_subdirectory(matching)    # descriptor matching, pair selection, geometric verification
add_subdirectory(sfm)         # tracks, incremental mapper, bundle adjustment, loop closing
add_subdirectory(stereo)      # rectification, census/SGM matching, depth, fused clouds
add_subdirectory(hull)        # visual hull: silhouettes, octree carving, marching cubes
add_subdirectory(pipeline)    # workspace, stages, planner, reports
