// jamfam: the command-line front end. Registers the subcommands (app/cmd/, one file each)
// and turns the library's typed errors into messages and exit codes:
//   0 success; 1 `check` found a packing that is not certified or disagrees with its record;
//   2 bad input (arguments, file contents); 3 `jam`: some seeds did not give a certified
//   packing (each is reported on stderr); 4 I/O error (filesystem errors included); 5 internal
//   numeric failure (docs/errors.md).
#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <vector>

#include "cli.hpp"
#include "commands.hpp"
#include "jamfam/base/errors.hpp"

using namespace jamfam;

int main(int argc, char** argv) {
  CLI::App app{"jamfam: jammed packings of bidisperse harmonic disks in a Lees-Edwards cell"};
  app.require_subcommand(1);
  app.set_version_flag("--version", JAMFAM_VERSION);
  const std::vector<cli::Command> commands = {
      cli::add_jam(app),     cli::add_check(app),        cli::add_relax(app),  cli::add_enumerate(app),
      cli::add_merge(app),   cli::add_stats(app),        cli::add_export(app), cli::add_trace(app),
      cli::add_explore(app), cli::add_explore_work(app), cli::add_paths(app), cli::add_walk(app),  cli::add_families(app),
      cli::add_shear(app),   cli::add_ensemble(app),     cli::add_theory(app)};
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    // --help and --version print to standard output: it must have arrived (`> /dev/full`).
    std::cout.flush();
    if (!std::cout || std::fflush(stdout) != 0 || std::ferror(stdout)) {
      std::cerr << "jamfam: I/O error: write failed on standard output\n";
      return 4;
    }
    return rc == 0 ? 0 : 2;
  }
  // An option given an empty value ("--gamma ''") is bad input, never a silent 0; an integer
  // option takes a plain integer in range (CLI11 reads "1e20" and "99999999999999999999" as
  // 2^63 - 1: a clamp, never what was meant).
  for (const auto& c : commands)
    if (*c.sub)
      for (const CLI::Option* opt : c.sub->get_options())
        if (opt->get_type_size() > 0)
          for (const auto& r : opt->results()) {
            if (r.empty()) {
              std::cerr << "jamfam: error: option " << opt->get_name() << " was given an empty value\n";
              return 2;
            }
            const std::string type = opt->get_type_name();
            if ((type == "INT" || type == "UINT") && !cli::plain_integer(r)) {
              std::cerr << "jamfam: error: option " << opt->get_name()
                        << " takes an integer in [-2^63, 2^63), got '" << bounded_message(r) << "'\n";
              return 2;
            }
          }
  try {
    for (const auto& c : commands)
      if (*c.sub) {
        const int rc = c.run();
        // What went to standard output must have arrived (e.g. `check ... > /dev/full`).
        std::cout.flush();
        if (!std::cout || std::fflush(stdout) != 0 || std::ferror(stdout))
          throw cli::ExitError{4, "write failed on standard output"};
        return rc;
      }
  } catch (const cli::ExitError& e) {
    std::cerr << "jamfam: error: " << bounded_message(e.message) << '\n';
    return e.code;
  } catch (const InvalidArgument& e) {
    std::cerr << "jamfam: invalid argument: " << bounded_message(e.what()) << '\n';
    return 2;
  } catch (const FormatError& e) {
    std::cerr << "jamfam: bad input: " << bounded_message(e.what()) << '\n';
    return 2;
  } catch (const IoError& e) {
    std::cerr << "jamfam: I/O error: " << bounded_message(e.what()) << '\n';
    return 4;
  } catch (const std::filesystem::filesystem_error& e) {  // e.g. --out names an existing file
    std::cerr << "jamfam: I/O error: " << bounded_message(e.what()) << '\n';
    return 4;
  } catch (const NumericError& e) {
    std::cerr << "jamfam: numeric failure: " << bounded_message(e.what()) << '\n';
    return 5;
  } catch (const std::exception& e) {
    std::cerr << "jamfam: internal error: " << bounded_message(e.what()) << '\n';
    return 5;
  }
  return 0;
}
