mvr_module(core DEPS Eigen3::Eigen fmt::fmt PRIVATE_DEPS TBB::tbb)
