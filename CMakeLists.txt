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
# -fno-trapping-math lets the compiler turn floating-point selects into branch-free code
# (the engine never enables floating-point traps). -ffp-contract=off: no fused multiply-add
# behind the code's back. The collision test must compute "approaching" exactly as the
# prediction did; with FMA contraction the two places rounded differently, and a collapsing
# cluster (alpha = 0.05, no TC model) livelocked on one pair: 15902 "receding" skips at one
# instant. Without contraction a -march=native and a portable build give bit-identical
# trajectories, at no measured cost.
target_compile_options(_core PRIVATE -O3 -fno-math-errno -fno-trapping-math -ffp-contract=off)
# The engine is compiled where it runs (pip install . builds from source), so by default it
# uses the host's instruction set (AVX2: 2-5% more collisions per second, measured).
# Turn off to build a wheel for other machines:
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
