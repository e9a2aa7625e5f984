# The compiled part of harpy_wbc: the whole-body tick (harpy_wbc/native/wbc_tick.cpp) as the Python module
# harpy_wbc.native._wbc_tick, built by scikit-build-core at `pip install`. It compiles against Pinocchio and Eigen
# from the `pin` and `cmeel-eigen` wheels (their cmeel.prefix) and DAQP's C sources, which come from DAQP's
# published source package (cmake/daqp.cmake), checked by its SHA-256; no third-party source is in this repository.
cmake_minimum_required(VERSION 3.18)
project(harpy_wbc_native LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
# The library is compiled on the machine that runs it, so by default it uses all of that machine's instructions.
set(HARPY_WBC_NATIVE_ARCH "-march=native" CACHE STRING "target CPU flag (e.g. -march=x86-64-v2 for a portable build)")

find_package(Python 3.11 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 CONFIG REQUIRED)

# Pinocchio's and Eigen's headers and libraries: the cmeel.prefix next to the installed pin package
execute_process(
  COMMAND "${Python_EXECUTABLE}" -c
    "import pathlib, pinocchio; p = [q / 'cmeel.prefix' for q in pathlib.Path(pinocchio.__file__).resolve().parents if (q / 'cmeel.prefix' / 'include' / 'pinocchio').is_dir()]; print(p[0] if p else '')"
  OUTPUT_VARIABLE CMEEL_PREFIX OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE _found_pin)
if(NOT _found_pin EQUAL 0 OR CMEEL_PREFIX STREQUAL "")
  message(FATAL_ERROR "cannot find Pinocchio's headers (cmeel.prefix/include/pinocchio) next to the pin package")
endif()
if(NOT EXISTS "${CMEEL_PREFIX}/include/eigen3/Eigen/Dense")
  message(FATAL_ERROR "Eigen headers missing in ${CMEEL_PREFIX}/include/eigen3 (the cmeel-eigen package provides them)")
endif()

include(cmake/daqp.cmake)

pybind11_add_module(_wbc_tick MODULE NO_EXTRAS harpy_wbc/native/wbc_tick.cpp harpy_wbc/native/measurement_check.cpp)
target_include_directories(_wbc_tick PRIVATE "${CMEEL_PREFIX}/include" "${CMEEL_PREFIX}/include/eigen3")
target_compile_definitions(_wbc_tick PRIVATE BOOST_MPL_LIMIT_LIST_SIZE=30 BOOST_MPL_LIMIT_VECTOR_SIZE=30
                           PINOCCHIO_WITH_URDFDOM)
target_compile_options(_wbc_tick PRIVATE -O3 ${HARPY_WBC_NATIVE_ARCH})
target_link_directories(_wbc_tick PRIVATE "${CMEEL_PREFIX}/lib")
target_link_libraries(_wbc_tick PRIVATE daqp_static pinocchio_parsers pinocchio_default)
# at run time, Pinocchio's libraries are the installed pin wheel's: site-packages/cmeel.prefix/lib, two levels up
set_target_properties(_wbc_tick PROPERTIES INSTALL_RPATH "$ORIGIN/../../cmeel.prefix/lib" BUILD_WITH_INSTALL_RPATH ON)
install(TARGETS _wbc_tick LIBRARY DESTINATION harpy_wbc/native)
