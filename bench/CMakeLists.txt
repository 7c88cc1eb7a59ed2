add_executable(bench_jam bench_jam.cpp)
target_link_libraries(bench_jam PRIVATE jamfam_core)
