cmake_minimum_required(VERSION 3.20)
project(jamfam VERSION 0.1.0 LANGUAGES C CXX)

# Release by default: the tool is numerics-bound and the tests run protocol 1 many times.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(JAMFAM_BUILD_TESTS "Build the Catch2 unit tests" ON)
option(JAMFAM_BUILD_BENCH "Build the opt-in benchmarks in bench/" OFF)
# The Python package (python/, docs/python.md): built when pybind11 and Python's headers are
# found (scripts/install-deps.sh installs them), for Debian's /usr/bin/python3 by default.
option(JAMFAM_PYTHON "Build the Python package jamfam (pybind11)" ON)
# AddressSanitizer + UndefinedBehaviorSanitizer for every target (scripts/sanitize.sh; CI's
# second build). Any UB report aborts (no recovery), so a test that triggers one fails.
option(JAMFAM_SANITIZE "Build with -fsanitize=address,undefined" OFF)
if(JAMFAM_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# ---- Dependencies: all from Debian 12 packages (scripts/install-deps.sh) ----
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(fmt REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(CGAL REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt)
find_package(Threads REQUIRED)

# SuiteSparse 5.12 ships no CMake config: find headers and libraries into one target.
find_path(SUITESPARSE_INCLUDE_DIR umfpack.h PATH_SUFFIXES suitesparse REQUIRED)
foreach(lib umfpack klu btf spqr cholmod amd colamd camd ccolamd suitesparseconfig)
  find_library(SUITESPARSE_${lib}_LIBRARY ${lib} REQUIRED)
  list(APPEND SUITESPARSE_LIBRARIES ${SUITESPARSE_${lib}_LIBRARY})
endforeach()
find_package(BLAS REQUIRED)
find_package(LAPACK REQUIRED)
add_library(jamfam_suitesparse INTERFACE)
target_include_directories(jamfam_suitesparse SYSTEM INTERFACE ${SUITESPARSE_INCLUDE_DIR})
target_link_libraries(jamfam_suitesparse INTERFACE ${SUITESPARSE_LIBRARIES} ${LAPACK_LIBRARIES} ${BLAS_LIBRARIES})

# nauty: headers under nauty/ (nausparse.h) and the multiarch nauty.h; its TLS macro needs
# _Thread_local spelled for C++.
find_path(NAUTY_INCLUDE_DIR nauty.h PATH_SUFFIXES nauty REQUIRED)
find_library(NAUTY_LIBRARY nauty REQUIRED)
add_library(jamfam_nauty INTERFACE)
target_include_directories(jamfam_nauty SYSTEM INTERFACE ${NAUTY_INCLUDE_DIR})
target_compile_definitions(jamfam_nauty INTERFACE _Thread_local=thread_local)
target_link_libraries(jamfam_nauty INTERFACE ${NAUTY_LIBRARY})

if(JAMFAM_BUILD_TESTS)
  find_package(Catch2 2.13 REQUIRED)
endif()
if(JAMFAM_PYTHON)
  if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python_EXECUTABLE /usr/bin/python3)  # Debian's interpreter, the one with numpy
  endif()
  find_package(Python 3.9 COMPONENTS Interpreter Development.Module)
  set(PYBIND11_FINDPYTHON ON)
  find_package(pybind11 2.10 CONFIG QUIET)
  if(NOT Python_FOUND OR NOT pybind11_FOUND)
    message(STATUS "jamfam: pybind11 or Python headers not found: the Python package is not built "
                   "(scripts/install-deps.sh installs pybind11-dev and python3-dev)")
    set(JAMFAM_PYTHON OFF)
  endif()
endif()

# ---- The library ----
add_library(jamfam_core
  src/jamfam/geometry/cell.cpp
  src/jamfam/geometry/model.cpp
  src/jamfam/geometry/pair_kernel_avx2.cpp
  src/jamfam/solvers/fire.cpp
  src/jamfam/solvers/settle.cpp
  src/jamfam/network/sparse_lu.cpp
  src/jamfam/network/network.cpp
  src/jamfam/network/network_key.cpp
  src/jamfam/network/self_stress.cpp
  src/jamfam/protocols/protocol.cpp
  src/jamfam/storage/packing_io.cpp
  src/jamfam/storage/check.cpp
  src/jamfam/storage/catalogue.cpp
  src/jamfam/storage/sql.cpp
  src/jamfam/statistics/stats.cpp
  src/jamfam/statistics/survival.cpp
  src/jamfam/storage/export.cpp
  src/jamfam/storage/jobs.cpp
  src/jamfam/base/output_file.cpp
  src/jamfam/solvers/onset_ipopt.cpp
  src/jamfam/geometry/power_pairs.cpp
  src/jamfam/protocols/onset_finder.cpp
)
target_include_directories(jamfam_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_compile_options(jamfam_core PRIVATE -Wall -Wextra -Wpedantic)
# No contraction of a * b + c into FMA anywhere (PUBLIC: the pair-loop templates are also
# instantiated in tests and the Python module). The baseline x86-64 target has no FMA, so this
# changes nothing there; with -march=native it keeps the AVX2 pair kernel and the scalar loop
# bit-identical (src/jamfam/geometry/pair_kernel_avx2.cpp), which GCC's default
# -ffp-contract=fast would not.
target_compile_options(jamfam_core PUBLIC -ffp-contract=off)
target_compile_definitions(jamfam_core PUBLIC JAMFAM_VERSION="${PROJECT_VERSION}")
target_link_libraries(jamfam_core
  PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json
  PRIVATE jamfam_suitesparse jamfam_nauty fmt::fmt SQLite::SQLite3 PkgConfig::IPOPT CGAL::CGAL)

# Enumeration: protocol 1 over seeds x gamma into the catalogue, and its statistics (issue 3).
add_library(jamfam_enumerate enumerate/enumerate.cpp enumerate/catalogue_stats.cpp)
target_include_directories(jamfam_enumerate PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/enumerate)
target_compile_options(jamfam_enumerate PRIVATE -Wall -Wextra -Wpedantic)
target_link_libraries(jamfam_enumerate PUBLIC jamfam_core PRIVATE Threads::Threads)

# The paper's theory: protocol 1/2/3 ensembles over seeds (resumable CSV) and the tables (issue 5).
add_library(jamfam_theory theory/ensemble.cpp theory/theory_tables.cpp)
target_include_directories(jamfam_theory PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/theory)
target_compile_options(jamfam_theory PRIVATE -Wall -Wextra -Wpedantic)
target_link_libraries(jamfam_theory PUBLIC jamfam_core PRIVATE Threads::Threads)

# Continuation of geometrical families (issue 4).
add_library(jamfam_families families/continuation.cpp families/trace.cpp families/explore.cpp families/explore_work.cpp families/paths.cpp families/walk.cpp families/walk_store.cpp families/family_store.cpp
  families/family_tables.cpp families/family_check.cpp)
target_include_directories(jamfam_families PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/families)
target_compile_options(jamfam_families PRIVATE -Wall -Wextra -Wpedantic)
target_link_libraries(jamfam_families PUBLIC jamfam_core PRIVATE jamfam_suitesparse)

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/app/main.cpp)
add_executable(jamfam app/main.cpp app/cmd/jam.cpp app/cmd/check.cpp app/cmd/relax.cpp app/cmd/enumerate.cpp
  app/cmd/merge.cpp app/cmd/stats.cpp app/cmd/export.cpp app/cmd/trace.cpp app/cmd/explore.cpp app/cmd/paths.cpp app/cmd/walk.cpp app/cmd/families.cpp
  app/cmd/shear.cpp app/cmd/ensemble.cpp app/cmd/theory.cpp)
target_include_directories(jamfam PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/app)
target_link_libraries(jamfam PRIVATE jamfam_core jamfam_enumerate jamfam_theory jamfam_families CLI11::CLI11 fmt::fmt Threads::Threads)
target_compile_options(jamfam PRIVATE -Wall -Wextra)
endif()

if(JAMFAM_BUILD_TESTS)
  enable_testing()
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/tests/CMakeLists.txt)
    add_subdirectory(tests)
  endif()
endif()
if(JAMFAM_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(JAMFAM_PYTHON)
  # The extension module links the static libraries into a shared object.
  set_target_properties(jamfam_core jamfam_families PROPERTIES POSITION_INDEPENDENT_CODE ON)
  add_subdirectory(python)
endif()
if(TARGET jamfam)
  install(TARGETS jamfam RUNTIME DESTINATION bin)
endif()
