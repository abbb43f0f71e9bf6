# fuzzypi_native: the compiled control step (IK and Fuzzy-PI) and the plants' bookkeeping, a
# nanobind extension built by scikit-build-core (scripts/setup.sh installs it into the venv).
cmake_minimum_required(VERSION 3.15...3.27)
project(fuzzypi_native LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(Python 3.10 COMPONENTS Interpreter Development.Module REQUIRED)
find_package(nanobind CONFIG REQUIRED)

# MuJoCo's headers, from the `mujoco` wheel that the venv holds (requirements pin it). The
# library itself is not linked: the MuJoCo plant finds the one that `import mujoco` loaded.
execute_process(
  COMMAND "${Python_EXECUTABLE}" -c
          "import mujoco, os; print(os.path.join(os.path.dirname(mujoco.__file__), 'include'))"
  OUTPUT_VARIABLE MUJOCO_INCLUDE OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE mujoco_found)
if(NOT mujoco_found EQUAL 0 OR NOT EXISTS "${MUJOCO_INCLUDE}/mujoco/mujoco.h")
  message(FATAL_ERROR "fuzzypi_native needs the mujoco package's headers: pip install mujoco")
endif()

# NOMINSIZE: the maths at -O2/-O3 as CMake's Release sets, not nanobind's default -Os.
nanobind_add_module(_native NB_STATIC NOMINSIZE
  src/module.cpp src/ik_core.cpp src/controller_core.cpp src/plant_core.cpp src/mujoco_core.cpp)
target_include_directories(_native PRIVATE "${MUJOCO_INCLUDE}")
target_link_libraries(_native PRIVATE ${CMAKE_DL_LIBS})
# IEEE arithmetic as written, on every CPU: no contraction of a * b + c into an FMA (GCC's
# default on CPUs that have one), no reassociation; no -march, so the baseline instruction set.
target_compile_options(_native PRIVATE -ffp-contract=off -fno-fast-math -Wall -Wextra)
install(TARGETS _native LIBRARY DESTINATION fuzzypi_native)
