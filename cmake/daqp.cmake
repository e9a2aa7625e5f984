# DAQP's C sources from its published source package (daqp 0.11.0's sdist carries csrc/), checked by SHA-256.
# The sdist comes from the Python package index through pip, or from -DDAQP_SDIST=/path/daqp-0.11.0.tar.gz offline.
set(DAQP_VERSION 0.11.0)
set(DAQP_SHA256 2f27baf18d2acca14186498e651b34e0bed455627e777d3fd8ba655e7e40f920)
set(DAQP_SDIST "" CACHE FILEPATH "daqp-${DAQP_VERSION}.tar.gz (fetched with pip when empty)")

set(_daqp_dir "${CMAKE_BINARY_DIR}/daqp-sdist")
if(DAQP_SDIST STREQUAL "")
  set(DAQP_SDIST "${_daqp_dir}/daqp-${DAQP_VERSION}.tar.gz")
  if(NOT EXISTS "${DAQP_SDIST}")
    execute_process(
      COMMAND "${Python_EXECUTABLE}" -m pip download --quiet --no-binary :all: --no-deps
              "daqp==${DAQP_VERSION}" -d "${_daqp_dir}"
      RESULT_VARIABLE _pip_result ERROR_VARIABLE _pip_error)
    if(NOT _pip_result EQUAL 0 OR NOT EXISTS "${DAQP_SDIST}")
      message(FATAL_ERROR "could not fetch daqp==${DAQP_VERSION}'s source package with pip "
                          "(pass -DDAQP_SDIST=/path/daqp-${DAQP_VERSION}.tar.gz to build offline):\n${_pip_error}")
    endif()
  endif()
endif()
file(SHA256 "${DAQP_SDIST}" _daqp_hash)
if(NOT _daqp_hash STREQUAL DAQP_SHA256)
  message(FATAL_ERROR "${DAQP_SDIST}: SHA-256 ${_daqp_hash}, expected ${DAQP_SHA256} (daqp ${DAQP_VERSION}'s sdist)")
endif()
file(ARCHIVE_EXTRACT INPUT "${DAQP_SDIST}" DESTINATION "${_daqp_dir}/src")
set(DAQP_ROOT "${_daqp_dir}/src/daqp-${DAQP_VERSION}/csrc")
file(GLOB DAQP_SOURCES "${DAQP_ROOT}/src/*.c")
add_library(daqp_static STATIC ${DAQP_SOURCES})
target_include_directories(daqp_static PUBLIC "${DAQP_ROOT}/include")
target_compile_options(daqp_static PRIVATE -O3 ${HARPY_WBC_NATIVE_ARCH})
target_compile_definitions(daqp_static PRIVATE NDEBUG)
set_target_properties(daqp_static PROPERTIES C_VISIBILITY_PRESET hidden)
