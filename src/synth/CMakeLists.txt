mvr_module(synth DEPS mvr::core mvr::io)
