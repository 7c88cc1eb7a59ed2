// Typed errors thrown by the jamfam library. The library never prints or exits: app/
// catches these and turns them into messages and exit codes. Every message names the
// offending input and its value.
#pragma once
#include <cstddef>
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

// A file's content is damaged (SQLite: "database disk image is malformed", a record row that is
// not a record): an I/O-level failure, which `check` reports as a failed verification.
struct CorruptError : IoError {
  using IoError::IoError;
};

// A third-party numeric library reported an internal failure (not a property of the input).
struct NumericError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// `what` cut to at most max_chars, saying how long it was: a message quoting its input (a 100 MB
// line of digits) stays readable.
inline std::string bounded_message(const std::string& what, std::size_t max_chars = 400) {
  if (what.size() <= max_chars) return what;
  return what.substr(0, max_chars) + "... (" + std::to_string(what.size()) + " characters in all)";
}

}  // namespace jamfam
