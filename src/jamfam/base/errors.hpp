// Typed errors thrown by the jamfam library. The library never prints or exits: app/
// catches these and turns them into messages and exit codes. Every message names the
// offending input and its value.
#pragma once
#include <stdexcept>
#include <string>

namespace jamfam {

// A caller passed a value outside a function's documented domain (odd N, NaN strain, ...).
struct InvalidArgument : std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

// A file or record could not be parsed or violates the documented format.
struct FormatError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Reading or writing a file failed at the operating-system level.
struct IoError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// A third-party numeric library reported an internal failure (not a property of the input).
struct NumericError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

}  // namespace jamfam
