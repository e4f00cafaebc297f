# The compiled closed loop (adaptive._native): Pinocchio's algorithms from the headers of the
# `pin` wheel (its cmeel prefix), Eigen from `cmeel-eigen`, bound with nanobind. Built by
# scikit-build-core at install; needs a C++17 compiler (g++ or clang++). Nothing is linked
# against Pinocchio's shared libraries: the algorithms used are header-only.
cmake_minimum_required(VERSION 3.18...3.31)
project(payload_capacity_native LANGUAGES NONE)

# The paper's arm ships inside the `robot` package.
install(DIRECTORY urdf/ DESTINATION robot/urdf)

# The compiled loop is optional: without a C++ compiler (or with -DPAYLOAD_NATIVE=OFF) the
# package installs without it and the Python loop runs (adaptive.native.available() is False).
option(PAYLOAD_NATIVE "Build the compiled closed loop (adaptive._native)" ON)
include(CheckLanguage)
check_language(CXX)
if(NOT PAYLOAD_NATIVE OR NOT CMAKE_CXX_COMPILER)
  message(WARNING "payload-capacity: the compiled closed loop is not built (no C++ compiler, "
                  "or PAYLOAD_NATIVE=OFF); the Python loop will run")
  return()
endif()
enable_language(CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(Python 3.11 REQUIRED COMPONENTS Interpreter Development.Module)
execute_process(
  COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
  OUTPUT_STRIP_TRAILING_WHITESPACE OUTPUT_VARIABLE nanobind_ROOT)
find_package(nanobind CONFIG REQUIRED)

# The cmeel prefix of the build environment: pinocchio, boost and eigen3 headers.
execute_process(
  COMMAND "${Python_EXECUTABLE}" -c
          "import cmeel, pathlib; print(pathlib.Path(cmeel.__file__).parents[1] / 'cmeel.prefix')"
  OUTPUT_STRIP_TRAILING_WHITESPACE OUTPUT_VARIABLE CMEEL_PREFIX
  RESULT_VARIABLE cmeel_found)
if(NOT cmeel_found EQUAL 0 OR NOT EXISTS "${CMEEL_PREFIX}/include/pinocchio/algorithm/aba.hpp")
  message(FATAL_ERROR "Pinocchio's headers were not found under the cmeel prefix "
                      "'${CMEEL_PREFIX}': the build needs the `pin` wheel (>= 4.1)")
endif()
if(NOT EXISTS "${CMEEL_PREFIX}/include/eigen3/Eigen/Core")
  message(FATAL_ERROR "Eigen's headers were not found under '${CMEEL_PREFIX}/include/eigen3': "
                      "the build needs the `cmeel-eigen` wheel")
endif()

# Pinocchio's algorithms in a library of their own (the long compile), the loop beside it.
add_library(payload_dynamics STATIC cpp/dynamics.cpp)
set_target_properties(payload_dynamics PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_include_directories(payload_dynamics SYSTEM PUBLIC
  "${CMEEL_PREFIX}/include" "${CMEEL_PREFIX}/include/eigen3")
target_compile_definitions(payload_dynamics PRIVATE
  BOOST_MPL_LIMIT_LIST_SIZE=30 BOOST_MPL_LIMIT_VECTOR_SIZE=30
  BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS BOOST_FUSION_INVOKE_MAX_ARITY=12
  # the loop's joint collection (dynamics.cpp) has no mimic joint: Pinocchio's model asks
  # boost::get for one, which must then answer "none" instead of failing to compile
  BOOST_VARIANT_USE_RELAXED_GET_BY_DEFAULT)
target_compile_options(payload_dynamics PRIVATE -O3)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  # GCC collects its garbage when its heap has grown by ggc-min-expand percent; on a machine
  # of 1 GB or more it takes 100. 30 (its value for a small machine) keeps this file's peak
  # near 1.4 GB instead of 1.6 at no measurable cost in time (benchmarks/install.py).
  target_compile_options(payload_dynamics PRIVATE --param=ggc-min-expand=30)
endif()

# one C++ file per Python one: integrators, reference, motor and loop (headers), the bindings,
# and the benchmarks' timers apart
nanobind_add_module(_native NB_STATIC cpp/bindings.cpp cpp/integrators.cpp cpp/bench.cpp)
target_link_libraries(_native PRIVATE payload_dynamics)
# Each of these two compiled in one translation unit (a unity build): nanobind's own library
# (what its src/nb_combined.cpp is for; its eleven files each parse Python's and nanobind's
# headers again: 25 s of CPU against 9) and the module's three files (21 s against 13). The
# Pinocchio file compiles beside them on the other core.
set_target_properties(nanobind-static _native PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 0)
target_compile_options(_native PRIVATE -O3)
# The interface's version: adaptive/native.py's `INTERFACE = N`, the one place it is written.
file(STRINGS "${CMAKE_CURRENT_SOURCE_DIR}/adaptive/native.py" native_interface
     REGEX "^INTERFACE = [0-9]+$")
string(REGEX REPLACE "^INTERFACE = ([0-9]+)$" "\\1" native_interface "${native_interface}")
if(NOT native_interface MATCHES "^[0-9]+$")
  message(FATAL_ERROR "adaptive/native.py has no line 'INTERFACE = N'")
endif()
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS adaptive/native.py)
target_compile_definitions(_native PRIVATE PAYLOAD_NATIVE_INTERFACE=${native_interface})
install(TARGETS _native LIBRARY DESTINATION adaptive)
