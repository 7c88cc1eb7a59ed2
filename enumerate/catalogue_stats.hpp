// Statistics of a catalogue (`jamfam stats`): CSV tables into a directory, built from the
// pure functions of jamfam/statistics/stats.hpp. Figures are drawn from these CSVs by
// scripts/plot_stats.py.
#pragma once
#include <nlohmann/json.hpp>
#include <string>

#include "jamfam/storage/catalogue.hpp"

namespace jamfam {

struct StatsOptions {
  int phi_bins = 0;          // bins of phi_J for P(phi) and the density; 0: automatic
  double mirror_tol = 1e-9;  // |phi| agreement for a mirror match (as the dedup)
};

// Writes saturation.csv, completeness.csv, hits.csv, phi_hist.csv, points.csv,
// gamma_independence.csv, mirror.csv, mirror_unmatched.csv and summary.json into dir (created
// if missing), all or none (OutputSet). Returns the summary (per gamma: seeds, distinct, Chao1, coverage; the
// chi-square test; the mirror check) for printing.
nlohmann::json write_stats(const Catalogue& cat, const std::string& dir, const StatsOptions& opt);

}  // namespace jamfam
