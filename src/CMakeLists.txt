# Modules, bottom to top: a module may only depend on modules listed above it.
add_subdirectory(core)        # ids, cameras, poses, reconstruction, logging, progress, threads
add_subdirectory(io)          # COLMAP models, PLY, PFM, images, feature files, atomic writes
add_subdirectory(estimators)  # RANSAC driver, minimal solvers, alignment
add_subdirectory(synth)       # synthetic scenes and models with exact ground truth
add_subdirectory(eval)        # metrics against ground truth
add_subdirectory(pipeline)    # workspace, stages, planner, reports
