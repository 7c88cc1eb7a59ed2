// The packing record: what jamfam writes and reads (docs/packing-format.md), and its JSON
// form "jamfam.packing/1", one object per line (JSON Lines) for collections.
#pragma once
#include <cstdint>
#include <istream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "jamfam/network/network.hpp"

namespace jamfam {

inline constexpr const char* kPackingFormat = "jamfam.packing/1";

struct Provenance {
  std::uint64_t seed = 0;
  std::string protocol;   // "protocol1", "relax", ...
  std::string method;     // "fire+bisection+newton", "fire+fast+newton", ...
  nlohmann::json params;  // resolved Params of every solver used
  std::string version = JAMFAM_VERSION;
};

template <int D>
struct Packing {
  Configuration<D> cfg;  // positions wrapped into the cell
  double phi = NAN;
  std::vector<Contact<D>> contacts;  // images consistent with the wrapped positions
  std::vector<int> rattlers;
  Mat<D> stress = Mat<D>::Zero();  // virial of the P = 1 self-stress
  double pressure = NAN, tau_over_p = NAN;
  Certificate cert;
  std::string network_key;
  Provenance prov;
  nlohmann::json extra = nlohmann::json::object();  // optional fields merged into the record
};

// Build the record from an exact onset: wrap positions (updating contact images so that
// r_c = x_j - x_i + h n still holds), compute the key.
template <int D>
Packing<D> make_packing(const Onset<D>& onset, Provenance prov);

// The Newton and certificate params a record was made with, for re-deriving it: read from
// provenance.params ("newton", "cert"; for protocol 2/3 records under "compression"),
// defaults for what the record does not state. The touching rule for the exact packing is
// cert.gap_tol (network.hpp). FormatError if a stated params object is malformed.
struct RederiveParams {
  NewtonParams newton;
  CertParams cert;
  ContactParams contact() const { return ContactParams{cert.gap_tol}; }
};
RederiveParams rederive_params(const nlohmann::json& record);

template <int D>
nlohmann::json to_json(const Packing<D>& p);

// Parse and validate one record (throws FormatError naming the field and the problem):
// format string, dim, N, finite positions inside the cell, positive diameters,
// contact indices in range.
template <int D>
Packing<D> packing_from_json(const nlohmann::json& j);

// The configuration alone (gamma, L, diameters, positions), as `jamfam check` re-derives
// everything from it; validates the same way.
template <int D>
Configuration<D> configuration_from_json(const nlohmann::json& j);

// gamma and gamma' are mirror partners (x -> -x maps one cell to the other) when
// gamma + gamma' is an integer (to 1e-9).
bool gammas_mirror(double gamma, double gamma_partner);
// The mirror x -> -x of a stored record (2D or 3D), re-expressed at gamma_partner (which must be a
// mirror partner of its gamma): its network key there, or "" if it does not certify.
std::string mirrored_key(const nlohmann::json& record, double gamma_partner);

// Parse one record's JSON text strictly: FormatError naming `where` for invalid JSON, a number
// beyond double's range (1e400) or a key given twice in one object; messages are bounded in
// length whatever the text.
nlohmann::json parse_record_text(const std::string& text, const std::string& where);
// Read a JSON Lines stream: one parsed object per non-empty line. Throws FormatError with
// the line number for non-JSON or truncated lines, and for an empty stream.
std::vector<nlohmann::json> read_json_lines(std::istream& in, const std::string& name);

}  // namespace jamfam
