# A project of a mvrecon user: it knows mvrecon only through the installed package config.
cmake_minimum_required(VERSION 3.22)
project(mvrecon_downstream LANGUAGES C CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(mvrecon 0.1 CONFIG REQUIRED)
message(STATUS "mvrecon_DIR=${mvrecon_DIR}")
add_executable(downstream main.cpp)
target_link_libraries(downstream PRIVATE mvr::sfm mvr::io)
