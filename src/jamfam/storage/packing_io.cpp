#include <algorithm>
#include <cmath>
#include <set>
#include <vector>

#include "jamfam/base/errors.hpp"
#include "jamfam/geometry/model.hpp"
#include "jamfam/network/network_key.hpp"
#include "jamfam/storage/packing.hpp"

namespace jamfam {

using nlohmann::json;

template <int D>
Packing<D> make_packing(const Onset<D>& onset, Provenance prov) {
  Packing<D> p;
  p.cfg = onset.cfg;
  const Cell<D> cell = p.cfg.cell();
  std::vector<IVec<D>> shift(p.cfg.N());
  for (int k = 0; k < p.cfg.N(); ++k) shift[k] = cell.wrap(p.cfg.x[k]);
  p.contacts = onset.net.contacts;
  // x = x_wrapped + h m, so r = x_j - x_i + h n = xw_j - xw_i + h (n + m_j - m_i).
  for (auto& c : p.contacts)
    for (int d = 0; d < D; ++d) c.n[d] += shift[c.j][d] - shift[c.i][d];
  for (int k = 0; k < p.cfg.N(); ++k)
    if (onset.net.rattler[k]) p.rattlers.push_back(k);
  p.phi = onset.phi;
  p.stress = onset.stress;
  p.pressure = p.stress.trace() / D;
  p.tau_over_p = onset.tau_over_p;
  p.cert = onset.cert;
  ContactNetwork<D> net = onset.net;
  net.contacts = p.contacts;
  p.network_key =
      onset.cert.certified || onset.cert.n_backbone > 0 ? network_key(net, p.cfg.shat, p.cfg.gamma) : "";
  p.prov = std::move(prov);
  return p;
}

namespace {
const char* kAxes = "xyz";
template <int D>
json stress_json(const Mat<D>& s) {
  json o = json::object();
  for (int a = 0; a < D; ++a)
    for (int b = a; b < D; ++b) o[std::string{kAxes[a], kAxes[b]}] = 0.5 * (s(a, b) + s(b, a));
  return o;
}
double num(const json& j, const char* key, const std::string& ctx) {
  if (!j.contains(key)) throw FormatError(ctx + ": missing field '" + key + "'");
  if (!j[key].is_number()) throw FormatError(ctx + ": field '" + key + "' is not a number");
  const double v = j[key].get<double>();
  if (!std::isfinite(v)) throw FormatError(ctx + ": field '" + key + "' is not finite");
  return v;
}
}  // namespace

template <int D>
json to_json(const Packing<D>& p) {
  json j;
  j["format"] = kPackingFormat;
  j["dim"] = D;
  j["N"] = p.cfg.N();
  j["L"] = p.cfg.L;
  j["gamma"] = p.cfg.gamma;
  if (p.cfg.pure != 0.0) j["pure_shear"] = p.cfg.pure;  // protocol 3's rectangular cell (cell.hpp)
  j["phi"] = p.phi;
  json d = json::array(), x = json::array(), c = json::array();
  for (double s : p.cfg.shat) d.push_back(p.cfg.a * s);
  for (const auto& xi : p.cfg.x) {
    json v = json::array();
    for (int k = 0; k < D; ++k) v.push_back(xi[k]);
    x.push_back(v);
  }
  for (const auto& ct : p.contacts) {
    json img = json::array();
    for (int k = 0; k < D; ++k) img.push_back(ct.n[k]);
    c.push_back({{"i", ct.i}, {"j", ct.j}, {"image", img}, {"force", ct.force}});
  }
  j["diameters"] = d;
  j["positions"] = x;
  j["contacts"] = c;
  j["rattlers"] = p.rattlers;
  j["stress"] = stress_json<D>(p.stress);
  j["pressure"] = p.pressure;
  j["tau_over_p"] = p.tau_over_p;
  const auto& ce = p.cert;
  auto finite_or_null = [](double v) { return std::isfinite(v) ? json(v) : json(nullptr); };
  j["certificate"] = {{"max_residual", finite_or_null(ce.max_residual)},
                      {"min_gap", finite_or_null(ce.min_gap)},
                      {"min_force", finite_or_null(ce.min_force)},
                      {"rank_deficit", ce.rank_deficit},
                      {"isostatic", ce.isostatic},
                      {"hyperstatic", ce.hyperstatic},
                      {"n_self_stresses", ce.n_self_stresses},
                      {"certified", ce.certified},
                      {"n_contacts", ce.n_contacts},
                      {"n_backbone", ce.n_backbone},
                      {"reason", ce.reason}};
  j["network_key"] = p.network_key;
  j["provenance"] = {{"seed", p.prov.seed},
                     {"protocol", p.prov.protocol},
                     {"method", p.prov.method},
                     {"params", p.prov.params},
                     {"version", p.prov.version}};
  for (auto it = p.extra.begin(); it != p.extra.end(); ++it) j[it.key()] = it.value();
  return j;
}

// An integer field within [lo, hi] (no silent truncation of 0.5 or wrap-around of 2^32 + 32).
static long long int_in(const json& v, long long lo, long long hi, const std::string& what) {
  if (!v.is_number_integer()) throw FormatError(what + " must be an integer");
  const long long x =
      v.is_number_unsigned() && v.get<unsigned long long>() > static_cast<unsigned long long>(hi)
          ? hi + 1
          : v.get<long long>();
  if (x < lo || x > hi)
    throw FormatError(what + " must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " +
                      v.dump());
  return x;
}

template <int D>
Configuration<D> configuration_from_json_impl(const json& j);
template <int D>
Packing<D> packing_from_json_impl(const json& j);

template <int D>
Configuration<D> configuration_from_json(const json& j) {
  try {
    return configuration_from_json_impl<D>(j);
  } catch (const json::exception& e) {
    throw FormatError(std::string("packing: malformed field: ") + e.what());
  }
}
template <int D>
Packing<D> packing_from_json(const json& j) {
  try {
    return packing_from_json_impl<D>(j);
  } catch (const json::exception& e) {
    throw FormatError(std::string("packing: malformed field: ") + e.what());
  }
}

template <int D>
Configuration<D> configuration_from_json_impl(const json& j) {
  const std::string ctx = "packing";
  if (!j.is_object()) throw FormatError(ctx + ": not a JSON object");
  if (!j.contains("format") || j["format"] != kPackingFormat)
    throw FormatError(ctx + ": field 'format' must be \"" + kPackingFormat + "\"");
  if (!j.contains("dim") || !j["dim"].is_number_integer() || j["dim"].get<int>() != D)
    throw FormatError(ctx + ": field 'dim' must be " + std::to_string(D));
  Configuration<D> cfg;
  cfg.L = num(j, "L", ctx);
  cfg.gamma = num(j, "gamma", ctx);
  if (j.contains("pure_shear")) cfg.pure = num(j, "pure_shear", ctx);
  if (!(cfg.L > 0)) throw FormatError(ctx + ": L must be > 0");
  if (!j.contains("N")) throw FormatError(ctx + ": field 'N' missing");
  // The library's limit (kMaxParticles: the all-images pair search); beyond it a record is
  // refused before any work (N = 30 000 made check quadratic for seconds).
  const int N = static_cast<int>(int_in(j["N"], 1, kMaxParticles, ctx + ": field 'N'"));
  for (const char* key : {"diameters", "positions"})
    if (!j.contains(key) || !j[key].is_array() || static_cast<int>(j[key].size()) != N)
      throw FormatError(ctx + ": field '" + key + "' must be an array of N = " + std::to_string(N) +
                        " entries");
  std::vector<double> diam(N);
  for (int k = 0; k < N; ++k) {
    const auto& v = j["diameters"][k];
    if (!v.is_number() || !std::isfinite(v.get<double>()) || !(v.get<double>() > 0))
      throw FormatError(ctx + ": diameters[" + std::to_string(k) + "] must be a finite number > 0");
    diam[k] = v.get<double>();
  }
  cfg.a = *std::min_element(diam.begin(), diam.end());
  cfg.shat.resize(N);
  for (int k = 0; k < N; ++k) cfg.shat[k] = diam[k] / cfg.a;
  const Cell<D> cell = cfg.cell();
  cfg.x.resize(N);
  for (int k = 0; k < N; ++k) {
    const auto& v = j["positions"][k];
    if (!v.is_array() || static_cast<int>(v.size()) != D)
      throw FormatError(ctx + ": positions[" + std::to_string(k) + "] must have " + std::to_string(D) +
                        " components");
    for (int d = 0; d < D; ++d) {
      if (!v[d].is_number() || !std::isfinite(v[d].get<double>()))
        throw FormatError(ctx + ": positions[" + std::to_string(k) + "] is not finite");
      cfg.x[k][d] = v[d].get<double>();
    }
    const Vec<D> s = cell.to_affine(cfg.x[k]);
    for (int d = 0; d < D; ++d)
      if (s[d] < -kRecordTol || s[d] >= 1.0 + kRecordTol)
        throw FormatError(ctx + ": positions[" + std::to_string(k) +
                          "] is outside the cell (affine coordinate " + std::to_string(s[d]) + ")");
  }
  return cfg;
}

template <int D>
Packing<D> packing_from_json_impl(const json& j) {
  Packing<D> p;
  p.cfg = configuration_from_json_impl<D>(j);
  const std::string ctx = "packing";
  p.phi = num(j, "phi", ctx);
  const int N = p.cfg.N();
  if (!j.contains("contacts") || !j["contacts"].is_array())
    throw FormatError(ctx + ": field 'contacts' must be an array");
  for (const auto& c : j["contacts"]) {
    Contact<D> ct{};
    if (!c.is_object() || !c.contains("i") || !c.contains("j") || !c.contains("image") ||
        !c["i"].is_number_integer() || !c["j"].is_number_integer() || !c["image"].is_array() ||
        static_cast<int>(c["image"].size()) != D)
      throw FormatError(ctx + ": a contact must be {i, j, image: [" + std::to_string(D) +
                        " integers], force}");
    if (!c["i"].is_number_integer() || !c["j"].is_number_integer() || c["i"].get<long long>() < 0 ||
        c["i"].get<long long>() >= N || c["j"].get<long long>() < 0 || c["j"].get<long long>() >= N)
      throw FormatError(ctx + ": contact index out of range [0, N)");
    ct.i = c["i"].get<int>();
    ct.j = c["j"].get<int>();
    for (int d = 0; d < D; ++d)
      ct.n[d] = static_cast<int>(int_in(c["image"][d], -1'000'000, 1'000'000, ctx + ": contact image"));
    ct.force = c.contains("force") && c["force"].is_number() ? c["force"].get<double>() : NAN;
    p.contacts.push_back(ct);
  }
  if (j.contains("rattlers") && j["rattlers"].is_array())
    for (const auto& r : j["rattlers"])
      p.rattlers.push_back(static_cast<int>(int_in(r, 0, N - 1, ctx + ": rattler index")));
  if (j.contains("stress") && j["stress"].is_object()) {
    for (int a = 0; a < D; ++a)
      for (int b = a; b < D; ++b) {
        const std::string k{kAxes[a], kAxes[b]};
        p.stress(a, b) = p.stress(b, a) = num(j["stress"], k.c_str(), ctx + ".stress");
      }
  }
  p.pressure = j.contains("pressure") && j["pressure"].is_number() ? j["pressure"].get<double>() : NAN;
  p.tau_over_p =
      j.contains("tau_over_p") && j["tau_over_p"].is_number() ? j["tau_over_p"].get<double>() : NAN;
  if (j.contains("certificate") && j["certificate"].is_object()) {
    const auto& c = j["certificate"];
    auto get = [&](const char* k) { return c.contains(k) && c[k].is_number() ? c[k].get<double>() : NAN; };
    p.cert.max_residual = get("max_residual");
    p.cert.min_gap = get("min_gap");
    p.cert.min_force = get("min_force");
    p.cert.rank_deficit =
        c.contains("rank_deficit")
            ? static_cast<int>(int_in(c["rank_deficit"], -1, 1'000'000, ctx + ": rank_deficit"))
            : -1;
    p.cert.isostatic = c.value("isostatic", false);
    p.cert.certified = c.value("certified", false);
    p.cert.n_contacts = c.contains("n_contacts")
                            ? static_cast<int>(int_in(c["n_contacts"], 0, 100'000'000, ctx + ": n_contacts"))
                            : 0;
    p.cert.n_backbone =
        c.contains("n_backbone") ? static_cast<int>(int_in(c["n_backbone"], 0, N, ctx + ": n_backbone")) : 0;
    p.cert.reason = c.value("reason", std::string());
    // Records written before hyperstatic packings were certified lack the two fields; they
    // hold isostatic packings (or failures), so the defaults follow from the counts.
    const int iso_count = D * p.cert.n_backbone - D + 1;
    if (c.contains("hyperstatic") && !c["hyperstatic"].is_boolean())
      throw FormatError(ctx + ": certificate.hyperstatic must be true or false");
    p.cert.hyperstatic = c.contains("hyperstatic") ? c["hyperstatic"].get<bool>()
                                                   : p.cert.certified && p.cert.n_contacts > iso_count;
    p.cert.n_self_stresses =
        c.contains("n_self_stresses")
            ? static_cast<int>(int_in(c["n_self_stresses"], 0, 100'000'000, ctx + ": n_self_stresses"))
            : (p.cert.certified ? 1 : 0);
  }
  p.network_key = j.value("network_key", std::string());
  if (j.contains("provenance") && j["provenance"].is_object()) {
    const auto& pv = j["provenance"];
    if (pv.contains("seed") && !pv["seed"].is_number_unsigned())
      throw FormatError(ctx + ": provenance.seed must be a non-negative integer");
    p.prov.seed = pv.value("seed", std::uint64_t{0});
    p.prov.protocol = pv.value("protocol", std::string());
    p.prov.method = pv.value("method", std::string());
    p.prov.params = pv.value("params", json::object());
    p.prov.version = pv.value("version", std::string());
  }
  return p;
}

bool gammas_mirror(double a, double b) {
  const double s = a + b;
  return std::abs(s - std::round(s)) < 1e-9;
}

RederiveParams rederive_params(const json& record) {
  RederiveParams rp;
  const auto prov = record.find("provenance");
  if (prov == record.end() || !prov->is_object()) return rp;
  const auto params = prov->find("params");
  if (params == prov->end() || !params->is_object()) return rp;
  const json* p = &*params;
  if (auto c = p->find("compression"); c != p->end() && c->is_object()) p = &*c;
  if (auto n = p->find("newton"); n != p->end()) params_from_json(rp.newton, *n, "provenance.params.newton");
  if (auto c = p->find("cert"); c != p->end()) params_from_json(rp.cert, *c, "provenance.params.cert");
  return rp;
}

namespace {
template <int D>
std::string mirrored_key_d(const json& j, double gamma_partner) {
  Configuration<D> c = configuration_from_json<D>(j);
  if (!gammas_mirror(c.gamma, gamma_partner))
    throw InvalidArgument("mirrored_key: gamma' must equal -gamma modulo 1");
  for (auto& x : c.x) x[0] = -x[0];
  c.gamma = gamma_partner;  // -gamma and gamma_partner are the same lattice
  const RederiveParams rp = rederive_params(j);
  const auto on = exact_onset(c, rp.contact(), rp.newton, rp.cert);
  if (!on.cert.certified) return "";
  return network_key(on.net, on.cfg.shat, on.cfg.gamma);
}
}  // namespace

std::string mirrored_key(const json& j, double gamma_partner) {
  const int dim = j.value("dim", 2);
  if (dim == 2) return mirrored_key_d<2>(j, gamma_partner);
  if (dim == 3) return mirrored_key_d<3>(j, gamma_partner);
  throw FormatError("mirrored_key: dim must be 2 or 3, got " + std::to_string(dim));
}

namespace {
// A SAX pass that finds the first key given twice in one object (one set of keys per open
// object). Separate from the DOM parse: nlohmann's parser callback rescans containers and is
// quadratic on long arrays of objects.
struct DuplicateKeys {
  std::vector<std::set<std::string>> open;
  std::string duplicate;
  bool null() { return true; }
  bool boolean(bool) { return true; }
  bool number_integer(json::number_integer_t) { return true; }
  bool number_unsigned(json::number_unsigned_t) { return true; }
  bool number_float(json::number_float_t, const std::string&) { return true; }
  bool string(std::string&) { return true; }
  bool binary(json::binary_t&) { return true; }
  bool start_object(std::size_t) {
    open.emplace_back();
    return true;
  }
  bool key(std::string& k) {
    if (open.back().insert(k).second) return true;
    duplicate = k;
    return false;  // stop at the first
  }
  bool end_object() {
    open.pop_back();
    return true;
  }
  bool start_array(std::size_t) { return true; }
  bool end_array() { return true; }
  bool parse_error(std::size_t, const std::string&, const nlohmann::detail::exception&) { return false; }
};
}  // namespace

json parse_record_text(const std::string& text, const std::string& where) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::out_of_range& e) {  // 406: a number beyond double's range (1e400)
    throw FormatError(where + ": a number is out of the range of double: " + bounded_message(e.what(), 200));
  } catch (const json::exception& e) {
    throw FormatError(where + ": not valid JSON (truncated or corrupt): " + bounded_message(e.what(), 200));
  }
  DuplicateKeys dk;
  json::sax_parse(text, &dk);
  if (!dk.duplicate.empty())
    throw FormatError(where + ": key '" + bounded_message(dk.duplicate, 80) +
                      "' appears twice in one object (which one is meant is ambiguous)");
  return j;
}

std::vector<json> read_json_lines(std::istream& in, const std::string& name) {
  std::vector<json> out;
  std::string line;
  long lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    out.push_back(parse_record_text(line, name + ":" + std::to_string(lineno)));
  }
  if (in.bad()) throw IoError(name + ": read error");
  if (out.empty()) throw FormatError(name + ": empty file (no packing records)");
  return out;
}

#define JAMFAM_INSTANTIATE(D)                                    \
  template Packing<D> make_packing(const Onset<D>&, Provenance); \
  template json to_json(const Packing<D>&);                      \
  template Packing<D> packing_from_json(const json&);            \
  template Configuration<D> configuration_from_json(const json&);
JAMFAM_INSTANTIATE(2)
JAMFAM_INSTANTIATE(3)
#undef JAMFAM_INSTANTIATE

}  // namespace jamfam
