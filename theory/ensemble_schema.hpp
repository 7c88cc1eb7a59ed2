// The columns of the ensemble's CSV tables (ensemble.hpp documents each column), defined
// once: run_ensemble writes each file's header and rows from them, and every reader (the
// resume in run_ensemble, write_theory_tables) finds a column by its name in the file's
// header line, never by position.
#pragma once
#include <array>
#include <cstddef>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "jamfam/base/errors.hpp"  // FormatError

namespace jamfam {

// p1.csv: one row per (gamma, seed) of protocol 1.
inline constexpr std::array<const char*, 13> kP1Columns{
    "gamma", "seed", "status", "phi_j",    "phi_fire",      "v_fire", "tau_over_p",
    "slope", "nc",   "nprime", "rattlers", "minimisations", "failure"};
// p2.csv (protocol 2) and p3.csv (protocol 3): one row per (seed, target phi).
inline constexpr std::array<const char*, 15> kP2Columns{
    "seed",   "phi",   "status",     "gamma_end", "shear_steps", "l2_sum", "l2na_sum", "l1_steps",
    "l1_sum", "phi_j", "tau_over_p", "slope",     "nc",          "nprime", "failure"};

// The header line (without '\n'): the names joined by commas.
template <std::size_t K>
std::string csv_header(const std::array<const char*, K>& cols) {
  std::string h;
  for (std::size_t k = 0; k < K; ++k) (h += k ? "," : "") += cols[k];
  return h;
}

// The position of `name` in the schema, at compile time: a name that is not a column of the
// table does not compile.
template <std::size_t K>
consteval std::size_t column_of(const std::array<const char*, K>& cols, std::string_view name) {
  for (std::size_t k = 0; k < K; ++k)
    if (std::string_view(cols[k]) == name) return k;
  throw "not a column of this table";
}
// One row (with '\n') from exactly one field per column of the schema, in its order.
template <std::size_t K, class... F>
std::string csv_row(const std::array<const char*, K>&, const F&... fields) {
  static_assert(sizeof...(F) == K, "a row has one field per column of its table");
  std::string row;
  ((row += fields, row += ','), ...);
  row.back() = '\n';
  return row;
}

// The columns of a file as its header line names them: index("phi_j") is the field of that
// column in each row (readers pass kP1Columns[column_of(kP1Columns, "phi_j")]); a column the
// file lacks is a FormatError naming the file and the column.
class CsvColumns {
 public:
  CsvColumns(const std::string& file, const std::vector<std::string>& header)
      : file_(file), n_(header.size()) {
    for (std::size_t k = 0; k < header.size(); ++k) at_.emplace(header[k], k);
  }
  std::size_t index(const std::string& name) const {
    const auto it = at_.find(name);
    if (it == at_.end()) throw FormatError("'" + file_ + "' has no column '" + name + "'");
    return it->second;
  }
  std::size_t size() const { return n_; }

 private:
  std::string file_;
  std::size_t n_;
  std::map<std::string, std::size_t> at_;
};

}  // namespace jamfam
