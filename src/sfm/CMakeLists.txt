mvr_module(sfm DEPS mvr::core mvr::io mvr::estimators mvr::eval
           PRIVATE_DEPS Ceres::ceres opengv nlohmann_json::nlohmann_json)
