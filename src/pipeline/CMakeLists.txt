mvr_module(pipeline DEPS mvr::core mvr::io mvr::estimators mvr::eval mvr::dist
           PRIVATE_DEPS mvr::synth mvr::features mvr::matching mvr::sfm mvr::stereo mvr::hull
                        nlohmann_json::nlohmann_json fmt::fmt)
# report.html inlines three.js from Debian's libjs-three when it is installed at run time; the
# build does not need it (report_view3d.cpp falls back to the static pictures).
set(MVR_THREEJS_DIR "/usr/share/javascript/three" CACHE PATH "Where report.html's three.js is read")
target_compile_definitions(mvr_pipeline PRIVATE MVR_THREEJS_DIR="${MVR_THREEJS_DIR}")
