cmake_minimum_required(VERSION 3.18)
project(granlmp LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(Python REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 CONFIG REQUIRED)

# The event-driven engine: C++ core in cpp/edmd, Python module granlmp.edmd._core.
file(GLOB EDMD_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cpp/edmd/*.cpp)
pybind11_add_module(_core MODULE ${EDMD_SOURCES})
target_include_directories(_core PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/cpp/edmd)
# -fno-trapping-math: floating-point selects may become branch-free (no traps are enabled).
# -ffp-contract=off: no fused multiply-add, so the collision test rounds exactly as the
# prediction did and native and portable builds give bit-identical trajectories
# (docs/engine-internals.md).
target_compile_options(_core PRIVATE -O3 -fno-math-errno -fno-trapping-math -ffp-contract=off)
# The engine is compiled where it runs (pip install . builds from source), so by default it
# uses the host's instruction set. Turn off to build a wheel for other machines:
#   pip install . -C cmake.define.GRANLMP_NATIVE=OFF
option(GRANLMP_NATIVE "Compile the event-driven engine for the building machine's CPU" ON)
if(GRANLMP_NATIVE)
  include(CheckCXXCompilerFlag)
  check_cxx_compiler_flag(-march=native GRANLMP_HAS_MARCH_NATIVE)
  if(GRANLMP_HAS_MARCH_NATIVE)
    target_compile_options(_core PRIVATE -march=native)
  endif()
endif()
install(TARGETS _core DESTINATION granlmp/edmd)

# LAMMPS input templates travel inside the wheel so an installed package finds them.
install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/lammps_inputs/ DESTINATION granlmp/lammps_inputs)
