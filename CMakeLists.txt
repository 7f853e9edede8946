# sinternet: the LAMMPS plugin (pair style sinter/coble, fix sinter/overdamped).
#
# Built by scikit-build-core during `pip install .`, against the headers shipped in the
# `lammps` wheel and the MPICH of the `mpich` wheel.  The wheel's LAMMPSConfig.cmake is broken
# (it names an `lmp` target that does not exist), so the headers are located through the
# installed Python package instead of find_package(LAMMPS).
cmake_minimum_required(VERSION 3.20)
project(sinternet LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(Python3 REQUIRED COMPONENTS Interpreter)

# Ask the installed `lammps` package where its headers are (importing it is not needed).
execute_process(
  COMMAND "${Python3_EXECUTABLE}" -c
          "import importlib.util, pathlib; s = importlib.util.find_spec('lammps'); print(pathlib.Path(s.origin).parent)"
  OUTPUT_VARIABLE LAMMPS_PYTHON_DIR OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE _rc)
if(NOT _rc EQUAL 0 OR NOT EXISTS "${LAMMPS_PYTHON_DIR}/include/lammps/pair.h")
  message(FATAL_ERROR "sinternet: cannot find the LAMMPS headers of the `lammps` Python package "
                      "(looked in '${LAMMPS_PYTHON_DIR}/include/lammps'); install the lammps[mpi] pinned in pyproject.toml first")
endif()
set(LAMMPS_INCLUDE_DIR "${LAMMPS_PYTHON_DIR}/include/lammps")

# MPI: the MPICH of the `mpich` wheel (headers and libmpi), the one liblammps.so is linked to.
execute_process(
  COMMAND "${Python3_EXECUTABLE}" -c
          "import importlib.metadata as m, pathlib; fs = [f for f in m.files('mpich') if f.name == 'mpi.h' or f.name.startswith('libmpi.so')]; print(';'.join(sorted({str(pathlib.Path(f.locate()).parent) for f in fs})))"
  OUTPUT_VARIABLE MPICH_DIRS OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE _rc)
find_path(MPICH_INCLUDE_DIR mpi.h HINTS ${MPICH_DIRS} NO_DEFAULT_PATH)
find_library(MPICH_LIBRARY NAMES mpi libmpi.so.12 HINTS ${MPICH_DIRS} NO_DEFAULT_PATH)
if(NOT MPICH_INCLUDE_DIR OR NOT MPICH_LIBRARY)
  message(FATAL_ERROR "sinternet: cannot find mpi.h and libmpi of the `mpich` wheel "
                      "(searched: '${MPICH_DIRS}'); install the lammps[mpi] pinned in pyproject.toml first")
endif()
# The LAMMPS version the plugin is compiled for, as LAMMPS spells it ("22 Jul 2025"): the
# headers of the wheel carry no version.h, so LAMMPS_VERSION is made from the version of its
# pkg-config file (2025.7.22.x); the plugin loader compares it with the running LAMMPS.
file(STRINGS "${LAMMPS_PYTHON_DIR}/pkgconfig/liblammps.pc" _lmp_pc REGEX "^Version:")
if(NOT _lmp_pc MATCHES "Version: *([0-9][0-9][0-9][0-9])\\.([0-9]+)\\.([0-9]+)")
  message(FATAL_ERROR "sinternet: cannot read the LAMMPS version from "
                      "'${LAMMPS_PYTHON_DIR}/pkgconfig/liblammps.pc' (got '${_lmp_pc}')")
endif()
set(_lmp_months Jan Feb Mar Apr May Jun Jul Aug Sep Oct Nov Dec)
math(EXPR _lmp_month_index "${CMAKE_MATCH_2} - 1")
list(GET _lmp_months ${_lmp_month_index} _lmp_month)
set(LAMMPS_VERSION_STRING "${CMAKE_MATCH_3} ${_lmp_month} ${CMAKE_MATCH_1}")
message(STATUS "sinternet: LAMMPS headers ${LAMMPS_INCLUDE_DIR} (LAMMPS ${LAMMPS_VERSION_STRING})")
message(STATUS "sinternet: MPICH ${MPICH_INCLUDE_DIR} ${MPICH_LIBRARY}")

add_library(sinternetplugin MODULE
  lammps_plugin/sinter_plugin.cpp
  lammps_plugin/pair_sinter_coble.cpp
  lammps_plugin/explicit_stability.cpp
  lammps_plugin/fix_sinter_overdamped.cpp
  lammps_plugin/fix_sinter_overdamped_keywords.cpp
  lammps_plugin/fix_sinter_overdamped_solve.cpp
  lammps_plugin/viscous_operator.cpp
  lammps_plugin/cg_solver.cpp
  lammps_plugin/sparse_ldl.cpp
  lammps_plugin/factor_preconditioner.cpp
  lammps_plugin/factor_link_update.cpp
  lammps_plugin/factor_added_links.cpp
  lammps_plugin/factor_gather.cpp
  lammps_plugin/unknowns.cpp
  lammps_plugin/solve_checks.cpp
  lammps_plugin/free_clusters.cpp
  lammps_plugin/step_control.cpp
  lammps_plugin/young_contacts.cpp
  lammps_plugin/closing_gaps.cpp)
# LAMMPS in the wheel was built with -DLAMMPS_SMALLBIG (the default integer sizes).
target_compile_definitions(sinternetplugin PRIVATE LAMMPS_SMALLBIG
                           "LAMMPS_VERSION=\"${LAMMPS_VERSION_STRING}\"")
target_include_directories(sinternetplugin PRIVATE lammps_plugin ${LAMMPS_INCLUDE_DIR} ${MPICH_INCLUDE_DIR})
target_link_libraries(sinternetplugin PRIVATE ${MPICH_LIBRARY})
# -fopenmp-simd: honour '#pragma omp simd' (vectorised reductions in the CG loops of fix
# sinter/overdamped) without OpenMP threading or its runtime
target_compile_options(sinternetplugin PRIVATE -Wall -Wextra -O3 -fopenmp-simd)
# The plugin resolves LAMMPS symbols from the executable or liblammps.so that loads it.
set_target_properties(sinternetplugin PROPERTIES PREFIX "" SUFFIX ".so" OUTPUT_NAME "sinternetplugin")

install(TARGETS sinternetplugin LIBRARY DESTINATION sinternet/lib)
