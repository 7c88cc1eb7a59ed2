// Fuzz target (issue 14): the record reader and the command line's range and number parsers.
// Input: one selector byte, then the text. Every input must end in a result or in one of the
// typed errors the command layer turns into an exit code (FormatError, InvalidArgument,
// ExitError); anything else -- another exception, a crash, a sanitizer report -- is a finding.
// Built two ways: with libFuzzer (clang -fsanitize=fuzzer, LLVMFuzzerTestOneInput) or with the
// seeded mutator of fuzz_main.cpp (any compiler; what CTest runs, bounded, on the corpus).
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "cli.hpp"
#include "jamfam/base/errors.hpp"
#include "jamfam/storage/packing.hpp"

namespace {
using namespace jamfam;

// The reader as the commands use it: text -> JSON -> record of the dimension it states.
void read_record(const std::string& text) {
  const nlohmann::json j = parse_record_text(text, "fuzz:1");
  const int dim = cli::record_dim(j, "fuzz:1");
  if (dim == 2) {
    (void)packing_from_json<2>(j);
    (void)configuration_from_json<2>(j);
  } else {
    (void)packing_from_json<3>(j);
    (void)configuration_from_json<3>(j);
  }
}

void run(std::uint8_t which, const std::string& text) {
  switch (which % 4) {
    case 0:
      read_record(text);
      break;
    case 1:
      (void)cli::parse_gammas(text);
      break;
    case 2:
      (void)cli::parse_seed_range(text);
      break;
    default:
      (void)cli::parse_number_list(text, "--phi", 0.0, 1.0);
      break;
  }
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::string text(reinterpret_cast<const char*>(data) + 1, size - 1);
  try {
    run(data[0], text);
  } catch (const jamfam::FormatError&) {
  } catch (const jamfam::InvalidArgument&) {
  } catch (const jamfam::cli::ExitError& e) {
    if (e.code != 2) std::abort();  // parsers only ever refuse input
    if (e.message.size() > 100000) std::abort();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz: untyped exception from target %d: %s\n", data[0] % 4,
                 jamfam::bounded_message(e.what()).c_str());
    std::abort();
  }
  return 0;
}
