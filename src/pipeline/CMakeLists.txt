mvr_module(pipeline DEPS mvr::core mvr::io mvr::estimators mvr::eval
           PRIVATE_DEPS mvr::synth mvr::features mvr::matching mvr::sfm mvr::stereo mvr::hull
                        nlohmann_json::nlohmann_json fmt::fmt)
