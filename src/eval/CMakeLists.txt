mvr_module(eval DEPS mvr::core mvr::io mvr::estimators PRIVATE_DEPS nlohmann_json::nlohmann_json mvr_pcl)
