mvr_module(estimators DEPS mvr::core)
