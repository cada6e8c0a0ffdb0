# `cmake --install build --prefix P`: the public headers (P/include/mvr/), the module libraries
# (P/lib/libmvr_*.a), the mvrecon binary (P/bin/), the synthetic scenes (P/share/mvrecon/) and the
# CMake package config (P/lib/cmake/mvrecon/) that exports one target per module as mvr::<module>
# (mvr::core, mvr::io, ..., mvr::pipeline): find_package(mvrecon CONFIG REQUIRED) in a downstream
# project, then target_link_libraries(app PRIVATE mvr::sfm). tests/install/ checks all of it.
include(CMakePackageConfigHelpers)

get_property(mvr_module_targets GLOBAL PROPERTY MVR_MODULE_TARGETS)
install(TARGETS ${mvr_module_targets} EXPORT mvreconTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS mvrecon RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/include/mvr DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
        FILES_MATCHING PATTERN "*.h")
# mvrecon looks for a bare scene name (`mvrecon render smoke`) in ../share/mvrecon/ of its binary.
install(DIRECTORY ${PROJECT_SOURCE_DIR}/datasets-synthetic
        DESTINATION ${CMAKE_INSTALL_DATADIR}/mvrecon)

set(MVR_CONFIG_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/mvrecon)
install(EXPORT mvreconTargets NAMESPACE mvr:: DESTINATION ${MVR_CONFIG_DIR}
        FILE mvreconTargets.cmake)
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/mvreconConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/mvreconConfig.cmake
                              INSTALL_DESTINATION ${MVR_CONFIG_DIR})
# 0.x: a minor version may change the API, so only the same major.minor is compatible.
write_basic_package_version_file(${PROJECT_BINARY_DIR}/mvreconConfigVersion.cmake
                                 VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/mvreconConfig.cmake
              ${PROJECT_BINARY_DIR}/mvreconConfigVersion.cmake
              ${PROJECT_SOURCE_DIR}/cmake/mvreconPclTarget.cmake
        DESTINATION ${MVR_CONFIG_DIR})
