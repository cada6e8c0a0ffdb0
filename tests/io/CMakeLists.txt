mvr_test(io_test LABELS unit DEPS mvr::io mvr::synth exiv2lib
         SOURCES colmap_model_test.cpp ply_test.cpp pfm_test.cpp feature_file_test.cpp
                 bitmap_io_test.cpp match_file_test.cpp exif_test.cpp atomic_file_test.cpp)
mvr_test(io_colmap_test LABELS colmap DEPS mvr::io mvr::synth SOURCES colmap_interop_test.cpp)
