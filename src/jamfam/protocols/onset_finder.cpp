#include "jamfam/protocols/onset_finder.hpp"

#include "jamfam/base/errors.hpp"

namespace jamfam {

std::string to_string(OnsetMethod m) {
  switch (m) {
    case OnsetMethod::FireBisection:
      return "bisection";
    case OnsetMethod::FireNewton:
      return "fast";
    case OnsetMethod::Ipopt:
      return "ipopt";
  }
  return "?";
}

OnsetMethod onset_method_from_string(const std::string& s) {
  if (s == "bisection") return OnsetMethod::FireBisection;
  if (s == "fast") return OnsetMethod::FireNewton;
  if (s == "ipopt") return OnsetMethod::Ipopt;
  throw InvalidArgument("onset method must be 'fast', 'bisection' or 'ipopt', got '" + s + "'");
}

OnsetFinderParams fire_finder(const Protocol1Params& p) {
  OnsetFinderParams f;
  f.method = p.finish == Finish::Bisection ? OnsetMethod::FireBisection : OnsetMethod::FireNewton;
  f.protocol = p;
  return f;
}

template <int D>
OnsetFinderResult<D> find_onset(int N, double gamma, std::uint64_t seed, const OnsetFinderParams& p) {
  p.validate();
  OnsetFinderResult<D> res;
  if (p.method != OnsetMethod::Ipopt) {
    Protocol1Params q = p.protocol;
    q.finish = p.method == OnsetMethod::FireBisection ? Finish::Bisection : Finish::Fast;
    auto r = protocol1<D>(N, gamma, seed, q);
    res.status = r.certified ? OnsetStatus::Certified : OnsetStatus::Failed;
    res.reason = r.failure;
    res.onset = std::move(r.onset);
    res.phi_estimate = r.phi_fire;
    res.iterations = r.fire_iterations;
    res.steps = std::move(r.steps);
    res.minimisations = r.minimisations;
    res.newton_iterations = r.newton_first.iterations;
    res.v_estimate = r.v_fire;
    return res;
  }
  if (!std::isfinite(gamma) || std::abs(gamma) > kMaxAbsGamma)
    throw InvalidArgument("find_onset: gamma must be finite with |gamma| <= 1e3, got " +
                          std::to_string(gamma));
  // The same random start as protocol 1 (computed at gamma mod 1, reported at gamma).
  const double gr = gamma - std::floor(gamma);
  auto r = ipopt_onset<D>(random_configuration<D>(N, gr, p.protocol.phi0, seed), p.ipopt, p.protocol.newton,
                          p.protocol.cert);
  res.iterations = r.ipopt_iterations;
  res.phi_estimate = r.phi_ipopt;
  if (r.status != IpoptOnsetStatus::Certified) {
    res.reason = to_string(r.status) + ": " + r.reason;
    return res;
  }
  Configuration<D> c = r.onset.cfg;
  c.gamma = gamma;  // same lattice, the user's basis
  res.onset = exact_onset(c, ContactParams{p.protocol.cert.gap_tol}, p.protocol.newton, p.protocol.cert);
  res.status = res.onset.cert.certified ? OnsetStatus::Certified : OnsetStatus::Failed;
  if (!res.onset.cert.certified) res.reason = "not certified at the reported gamma: " + res.onset.cert.reason;
  return res;
}

template OnsetFinderResult<2> find_onset(int, double, std::uint64_t, const OnsetFinderParams&);
template OnsetFinderResult<3> find_onset(int, double, std::uint64_t, const OnsetFinderParams&);

}  // namespace jamfam
