// `jamfam families`: tables of the traced families of a catalogue (the family map, fits,
// links, the protocol-2 panel, coverage of the gamma range, the mirror-symmetry check)
// written as CSV; figures are drawn from them by scripts/plot_families.py.
#pragma once
#include <nlohmann/json.hpp>
#include <string>

#include "jamfam/storage/catalogue.hpp"

namespace jamfam {

// Writes families.csv, points.csv (the columns first), links.csv, protocol2.csv,
// coverage.csv, mirror.csv and pictures.jsonl (records of the start packings of the longest
// families) and summary.json into dir, all or none (OutputSet). Returns the summary for printing (counts, end
// types, the paper-family comparison, the mirror check).
nlohmann::json write_family_tables(const Catalogue& cat, const std::string& dir);

}  // namespace jamfam
