# cmake -P run_downstream.cmake: installs MVR_BUILD_DIR into MVR_WORK_DIR/prefix (removed first),
# configures, builds and runs the downstream project against it, and checks that nothing
# installed names the build or source tree. Any failed step fails the test.
function(run what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${what} failed (${rc}):\n${out}\n${err}")
  endif()
  set(run_output "${out}" PARENT_SCOPE)
endfunction()

set(prefix ${MVR_WORK_DIR}/prefix)
set(build ${MVR_WORK_DIR}/build)
file(REMOVE_RECURSE ${MVR_WORK_DIR})
file(MAKE_DIRECTORY ${MVR_WORK_DIR})

run("cmake --install" ${CMAKE_COMMAND} --install ${MVR_BUILD_DIR} --prefix ${prefix})
foreach(f bin/mvrecon include/mvr/sfm/bundle_adjustment.h lib/libmvr_pipeline.a
          lib/cmake/mvrecon/mvreconConfig.cmake lib/cmake/mvrecon/mvreconConfigVersion.cmake
          lib/cmake/mvrecon/mvreconTargets.cmake share/mvrecon/datasets-synthetic/smoke.json)
  if(NOT EXISTS ${prefix}/${f})
    message(FATAL_ERROR "the install lacks ${f}")
  endif()
endforeach()

# The installed text files must not point back into the tree they were built from.
get_filename_component(source_root ${MVR_DOWNSTREAM_SOURCE}/../../.. ABSOLUTE)
file(GLOB_RECURSE text_files ${prefix}/lib/cmake/*.cmake ${prefix}/include/*.h)
foreach(f ${text_files})
  file(READ ${f} text)
  foreach(tree ${MVR_BUILD_DIR} ${source_root})
    string(FIND "${text}" "${tree}/" at)
    if(NOT at EQUAL -1)
      message(FATAL_ERROR "${f} names the tree ${tree}")
    endif()
  endforeach()
endforeach()

run("installed mvrecon help-config" ${prefix}/bin/mvrecon help-config)
if(NOT run_output MATCHES "features")
  message(FATAL_ERROR "installed mvrecon help-config printed no options:\n${run_output}")
endif()

# ccache hashes paths relative to the work folder, so that reruns hit the cache.
set(launcher "")
if(MVR_CCACHE)
  set(launcher -DCMAKE_CXX_COMPILER_LAUNCHER=${MVR_CCACHE})
  set(ENV{CCACHE_BASEDIR} ${MVR_WORK_DIR})
  set(ENV{CCACHE_NOHASHDIR} 1)
endif()
# Only the prefix may provide mvrecon: no package registry, no build tree.
run("configure the downstream project" ${CMAKE_COMMAND} -S ${MVR_DOWNSTREAM_SOURCE} -B ${build}
    -G ${MVR_GENERATOR} -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH=${prefix}
    -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF -DCMAKE_CXX_COMPILER=${MVR_CXX_COMPILER}
    -DCMAKE_C_COMPILER=${MVR_C_COMPILER} ${launcher})
if(NOT run_output MATCHES "mvrecon_DIR=${prefix}/")
  message(FATAL_ERROR "mvrecon was not found in the fresh prefix:\n${run_output}")
endif()
run("build the downstream project" ${CMAKE_COMMAND} --build ${build})
run("run the downstream program" ${build}/downstream ${MVR_WORK_DIR})
message(STATUS "${run_output}")
