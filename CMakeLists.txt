# DeepIG: C++ core (static library), its GoogleTest binaries, and the deepig._core
# Python module. The core is compiled once per build tree and linked into both the
# tests and the module.
cmake_minimum_required(VERSION 3.18)
project(deepig LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(DEEPIG_BUILD_TESTS "Build the C++ GoogleTest binaries" OFF)
option(DEEPIG_BUILD_BENCHMARKS "Build the C++ profiling drivers in benchmarks/cpp" OFF)
if(DEFINED SKBUILD)
  set(DEEPIG_PYTHON_DEFAULT ON)
else()
  set(DEEPIG_PYTHON_DEFAULT OFF)
endif()
option(DEEPIG_BUILD_PYTHON "Build the deepig._core Python module" ${DEEPIG_PYTHON_DEFAULT})
# The network's hand-written kernels (nn/, docs/architecture.md) run on the widest vectors
# the build targets: a source build targets the machine it runs on; turn this off to
# build a wheel for other machines (x86 or aarch64): pip install . -Ccmake.define.DEEPIG_NATIVE=OFF
option(DEEPIG_NATIVE "Compile for the building machine's CPU (-march=native)" ON)
set(DEEPIG_SANITIZE "" CACHE STRING "Sanitizers for the C++ tests, e.g. address,undefined or thread")
# OpenCV draws the human-view frames and writes videos (render/human_renderer); the rest of
# the core needs none, so a build without it (make cpp-portable's aarch64 build) has
# every concept but that one. The Python module needs it.
option(DEEPIG_WITH_OPENCV "Build the human renderer and video writer (needs OpenCV)" ON)
# GoogleTest built from source (e.g. /usr/src/googletest) instead of an installed one:
# for cross builds, whose target has no installed GoogleTest.
set(DEEPIG_GTEST_SOURCE "" CACHE PATH "GoogleTest sources to build the tests against")

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
if(DEEPIG_WITH_OPENCV)
  find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs videoio)
endif()
find_package(Threads REQUIRED)

# Warnings are errors in our own code only (third-party targets are SYSTEM includes).
set(DEEPIG_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion -Werror)
# GCC 12 reports false "(may be) used uninitialized" errors inside its own AVX-512
# intrinsics headers (GCC bug 105593, fixed in GCC 13) when Eigen is built with
# -march=native on an AVX-512 machine; the diagnostic is emitted in our translation
# units, so it cannot be scoped to the system header.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  list(APPEND DEEPIG_WARNINGS -Wno-uninitialized -Wno-maybe-uninitialized)
endif()

file(GLOB_RECURSE DEEPIG_CORE_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/cpp/deepig/*.cc)
list(FILTER DEEPIG_CORE_SOURCES EXCLUDE REGEX "_test\\.cc$")
if(NOT DEEPIG_WITH_OPENCV)
  list(FILTER DEEPIG_CORE_SOURCES EXCLUDE REGEX "human_renderer\\.cc$")
endif()
add_library(deepig_core STATIC ${DEEPIG_CORE_SOURCES})
target_include_directories(deepig_core PUBLIC ${PROJECT_SOURCE_DIR}/cpp)
target_link_libraries(deepig_core PUBLIC Eigen3::Eigen Threads::Threads)
if(DEEPIG_WITH_OPENCV)
  target_include_directories(deepig_core SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
  target_link_libraries(deepig_core PUBLIC ${OpenCV_LIBS})
endif()
target_compile_options(deepig_core PRIVATE ${DEEPIG_WARNINGS})
# std::sqrt and friends need not set errno: without this, GCC keeps every sqrt a scalar
# call guarded for negative inputs, and loops such as Adam's update do not vectorise.
target_compile_options(deepig_core PRIVATE -fno-math-errno)
if(NOT DEEPIG_SANITIZE)
  target_compile_options(deepig_core PRIVATE $<$<CONFIG:Release>:-O3>)
endif()
if(DEEPIG_NATIVE)
  include(CheckCXXCompilerFlag)
  check_cxx_compiler_flag(-march=native DEEPIG_HAS_MARCH_NATIVE)
  if(DEEPIG_HAS_MARCH_NATIVE)
    target_compile_options(deepig_core PUBLIC -march=native)
  endif()
  # GCC vectorises with 256-bit registers by default even where AVX-512 exists; the
  # elementwise loops (ELU, Adam, the LSTM's gates) run on 512-bit ones like the kernels.
  check_cxx_compiler_flag(-mprefer-vector-width=512 DEEPIG_HAS_PREFER_512)
  if(DEEPIG_HAS_PREFER_512)
    target_compile_options(deepig_core PRIVATE -mprefer-vector-width=512)
  endif()
endif()

if(DEEPIG_SANITIZE)
  set(SAN_FLAGS -fsanitize=${DEEPIG_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  target_compile_options(deepig_core PUBLIC ${SAN_FLAGS})
  target_link_options(deepig_core PUBLIC ${SAN_FLAGS})
endif()

if(DEEPIG_BUILD_TESTS)
  enable_testing()
  if(DEEPIG_GTEST_SOURCE)
    add_subdirectory(${DEEPIG_GTEST_SOURCE} ${CMAKE_BINARY_DIR}/googletest EXCLUDE_FROM_ALL)
  else()
    find_package(GTest REQUIRED)
  endif()
  include(GoogleTest)
  file(GLOB_RECURSE DEEPIG_TEST_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/cpp/deepig/*_test.cc)
  if(NOT DEEPIG_WITH_OPENCV)
    list(FILTER DEEPIG_TEST_SOURCES EXCLUDE REGEX "human_renderer_test\\.cc$")
  endif()
  foreach(test_src ${DEEPIG_TEST_SOURCES})
    get_filename_component(test_name ${test_src} NAME_WE)
    add_executable(${test_name} ${test_src})
    target_link_libraries(${test_name} PRIVATE deepig_core GTest::gtest GTest::gtest_main)
    target_compile_options(${test_name} PRIVATE ${DEEPIG_WARNINGS})
    target_compile_definitions(${test_name} PRIVATE DEEPIG_HAVE_OPENCV=$<BOOL:${DEEPIG_WITH_OPENCV}>)
    gtest_discover_tests(${test_name} DISCOVERY_TIMEOUT 60)
  endforeach()
endif()

if(DEEPIG_BUILD_BENCHMARKS)
  file(GLOB DEEPIG_BENCH_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/benchmarks/cpp/*.cc)
  foreach(bench_src ${DEEPIG_BENCH_SOURCES})
    get_filename_component(bench_name ${bench_src} NAME_WE)
    add_executable(${bench_name} ${bench_src})
    target_link_libraries(${bench_name} PRIVATE deepig_core)
    target_compile_options(${bench_name} PRIVATE ${DEEPIG_WARNINGS})
  endforeach()
endif()

if(DEEPIG_BUILD_PYTHON AND NOT DEEPIG_WITH_OPENCV)
  message(FATAL_ERROR "the Python module needs OpenCV (render_rgb, write_video): "
                      "DEEPIG_WITH_OPENCV=ON")
endif()
if(DEEPIG_BUILD_PYTHON)
  find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
  find_package(pybind11 CONFIG REQUIRED)
  file(GLOB DEEPIG_BINDING_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/cpp/bindings/*.cc)
  pybind11_add_module(_core MODULE ${DEEPIG_BINDING_SOURCES})
  target_link_libraries(_core PRIVATE deepig_core)
  target_compile_options(_core PRIVATE ${DEEPIG_WARNINGS})
  install(TARGETS _core DESTINATION deepig)
endif()
