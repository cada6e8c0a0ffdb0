mvr_module(hull DEPS mvr::core mvr::io mvr::eval PRIVATE_DEPS opencv_core opencv_imgproc nlohmann_json::nlohmann_json)
