mvr_module(io DEPS mvr::core PRIVATE_DEPS opencv_core opencv_imgcodecs opencv_imgproc exiv2lib
           SQLite::SQLite3)
