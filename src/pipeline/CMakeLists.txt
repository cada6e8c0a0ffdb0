mvr_module(pipeline DEPS mvr::core mvr::io mvr::estimators mvr::eval
           PRIVATE_DEPS mvr::synth mvr::features nlohmann_json::nlohmann_json)
