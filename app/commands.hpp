// The subcommands of the jamfam executable: one file each under app/cmd/. Each add_X adds its
// subcommand to the CLI11 app, binds its options, and returns the function that runs it
// (bind -> validate -> one library call -> print). main.cpp only registers them and maps
// typed errors to exit codes. A new subcommand: one file in app/cmd/, its add_X here, one
// entry in main.cpp's list and one in CMakeLists.txt.
#pragma once
#include <functional>

namespace CLI {
class App;
}

namespace jamfam::cli {

struct Command {
  CLI::App* sub;             // the subcommand (selected when *sub is true after parsing)
  std::function<int()> run;  // runs it; returns the exit code
};

Command add_jam(CLI::App& app);
Command add_check(CLI::App& app);
Command add_relax(CLI::App& app);
Command add_enumerate(CLI::App& app);
Command add_merge(CLI::App& app);
Command add_stats(CLI::App& app);
Command add_export(CLI::App& app);
Command add_trace(CLI::App& app);
Command add_explore(CLI::App& app);
Command add_explore_work(CLI::App& app);  // in cmd/explore.cpp
Command add_paths(CLI::App& app);
Command add_walk(CLI::App& app);
Command add_families(CLI::App& app);
Command add_shear(CLI::App& app);
Command add_ensemble(CLI::App& app);
Command add_theory(CLI::App& app);

}  // namespace jamfam::cli
