mvr_module(estimators DEPS mvr::core PRIVATE_DEPS opengv Ceres::ceres)
