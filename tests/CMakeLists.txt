include(Catch)
add_executable(jamfam_tests
  test_main.cpp
  test_cell.cpp
  test_model.cpp
  test_fire.cpp
  test_network.cpp
  test_key.cpp
  test_self_stress.cpp
  test_hyperstatic.cpp
  test_explore.cpp
  test_walk.cpp
  test_paths.cpp
  test_trace_shards.cpp
  test_explore_work.cpp
  test_protocol.cpp
  test_io.cpp
  test_catalogue.cpp
  test_stats.cpp
  test_families.cpp
  test_graph_tables.cpp
  test_protocol2.cpp
  test_survival.cpp
  test_ensemble.cpp
  test_ipopt.cpp
  test_stability.cpp
  test_golden.cpp
  test_pair_law.cpp
  test_parallel.cpp
)
target_link_libraries(jamfam_tests PRIVATE jamfam_core jamfam_enumerate jamfam_theory jamfam_families SQLite::SQLite3 Catch2::Catch2)
target_compile_options(jamfam_tests PRIVATE -Wall -Wextra)
target_include_directories(jamfam_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
catch_discover_tests(jamfam_tests)
add_test(NAME cli_bad_input COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.sh $<TARGET_FILE:jamfam>)
add_test(NAME cli_enumerate COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli_enumerate_test.sh $<TARGET_FILE:jamfam>)
add_test(NAME cli_faults COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli_fault_test.sh $<TARGET_FILE:jamfam>)
# scripts/exact_density.py (every number of results/graph/exact) against independent computations.
add_test(NAME exact_density_py COMMAND /usr/bin/python3 -m pytest -q -p no:cacheprovider
         ${CMAKE_CURRENT_SOURCE_DIR}/test_exact_density.py)
set_tests_properties(exact_density_py PROPERTIES LABELS python ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1")
# Round 2 (issue 32): directory outputs, damaged family tables, one family writer at a time.
add_test(NAME cli_fault_graph COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli_fault_graph_test.sh $<TARGET_FILE:jamfam>)
add_test(NAME cli_walk COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli_walk_test.sh $<TARGET_FILE:jamfam>)
# bench/compare_hits.py (chi-square of two catalogues' hit frequencies) on a null case and a
# coarser protocol; needs /usr/bin/python3 with scipy (scripts/install-deps.sh).
add_test(NAME compare_hits COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/compare_hits_test.sh $<TARGET_FILE:jamfam>)

# The fuzz target (tests/fuzz/): the record reader and the range/number parsers, driven by the
# seeded mutator over the corpus in tests/fuzz/corpus/ for a bounded number of runs (under the
# sanitizer build, scripts/sanitize.sh, this is the CI fuzzing).
add_executable(fuzz_inputs fuzz/fuzz_inputs.cpp fuzz/fuzz_main.cpp)
target_link_libraries(fuzz_inputs PRIVATE jamfam_core jamfam_enumerate SQLite::SQLite3)
target_include_directories(fuzz_inputs PRIVATE ${PROJECT_SOURCE_DIR}/app)
target_compile_options(fuzz_inputs PRIVATE -Wall -Wextra)
set(JAMFAM_FUZZ_RUNS 20000 CACHE STRING "mutants the fuzz_inputs test runs")
add_test(NAME fuzz_inputs COMMAND fuzz_inputs ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus ${JAMFAM_FUZZ_RUNS} 1
         WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})

# The SLURM recipe (scripts/slurm/) on a one-node SLURM started by the test (label `cluster`;
# root; installs slurm-wlm and munge if missing). Release build only: it tests the recipe on a
# real scheduler, not memory; alone (RUN_SERIAL), so its jobs get the machine's cores.
if(NOT JAMFAM_SANITIZE)
  add_test(NAME slurm_recipe COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/slurm_test.sh $<TARGET_FILE:jamfam>)
  set_tests_properties(slurm_recipe PROPERTIES LABELS cluster TIMEOUT 1200 RUN_SERIAL TRUE)
endif()
