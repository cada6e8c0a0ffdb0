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

# The Python module from the prefix alone: imported with PYTHONPATH from a folder outside both
# trees, it is the installed file, and a call through it reaches the library (a model built and
# an option error with the stage's message).
if(MVR_PYTHON)
  set(site ${prefix}/${MVR_PYTHON_INSTALL_DIR})
  file(GLOB module ${site}/mvrecon*.so)
  if(NOT module)
    message(FATAL_ERROR "the install lacks the Python module in ${site}")
  endif()
  set(script [=[
import sys, numpy as np, mvrecon
assert mvrecon.__file__.startswith(sys.argv[1]), mvrecon.__file__
r = mvrecon.Reconstruction()
r.add_camera(1, "PINHOLE", 64, 48, [50.0, 50.0, 32.0, 24.0])
r.add_image(1, "a.png", 1, [1.0, 0, 0, 0], [0.0, 0, 0], np.zeros((2, 2)))
assert (r.num_cameras(), r.num_reg_images()) == (1, 1)
try:
    mvrecon.match_features(np.zeros((4, 128), np.uint8), np.zeros((4, 128), np.uint8), {"bogus": 1})
    raise SystemExit("no OptionError")
except mvrecon.OptionError as e:
    assert "matching.bogus: unknown option" in str(e), e
print("python module from the prefix:", mvrecon.__file__)
]=])
  file(WRITE ${MVR_WORK_DIR}/import_mvrecon.py "${script}")
  execute_process(COMMAND ${CMAKE_COMMAND} -E env PYTHONPATH=${site} PYTHONDONTWRITEBYTECODE=1
                          ${MVR_PYTHON} ${MVR_WORK_DIR}/import_mvrecon.py ${site}/
                  WORKING_DIRECTORY ${MVR_WORK_DIR} RESULT_VARIABLE rc OUTPUT_VARIABLE out
                  ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "the installed Python module failed (${rc}):\n${out}\n${err}")
  endif()
  message(STATUS "${out}")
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
