# fuzzypi_native: the compiled control step (IK and Fuzzy-PI), a nanobind extension built by
# scikit-build-core (scripts/setup.sh installs it into the venv).
cmake_minimum_required(VERSION 3.15...3.27)
project(fuzzypi_native LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(Python 3.10 COMPONENTS Interpreter Development.Module REQUIRED)
find_package(nanobind CONFIG REQUIRED)

# NOMINSIZE: the maths at -O2/-O3 as CMake's Release sets, not nanobind's default -Os.
nanobind_add_module(_native NB_STATIC NOMINSIZE
  src/module.cpp src/ik_core.cpp src/controller_core.cpp src/plant_core.cpp)
# IEEE arithmetic as written, on every CPU: no contraction of a * b + c into an FMA (GCC's
# default on CPUs that have one), no reassociation; no -march, so the baseline instruction set.
target_compile_options(_native PRIVATE -ffp-contract=off -fno-fast-math -Wall -Wextra)
install(TARGETS _native LIBRARY DESTINATION fuzzypi_native)
