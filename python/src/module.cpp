// _jamfam: the compiled half of the Python package `jamfam` (python/jamfam/__init__.py is the
// other half, with the docstrings users read). Each function is one library entry per job, as
// the CLI's commands are: records travel as their JSON text (byte-identical to the CLI's),
// arrays as numpy arrays. The GIL is released during C++ work; long jobs run on a worker
// thread while the calling thread polls for signals, so Ctrl-C stops them between seeds.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <exception>
#include <mutex>
#include <optional>
#include <thread>

#include "family_record.hpp"
#include "jamfam/base/errors.hpp"
#include "jamfam/base/parallel.hpp"
#include "jamfam/base/params.hpp"
#include "jamfam/geometry/model.hpp"
#include "jamfam/network/network.hpp"
#include "jamfam/protocols/onset_finder.hpp"
#include "jamfam/protocols/protocol.hpp"
#include "jamfam/storage/check.hpp"
#include "jamfam/storage/jobs.hpp"
#include "jamfam/storage/packing.hpp"
#include "trace.hpp"

namespace py = pybind11;
using nlohmann::json;

namespace jamfam::python {
namespace {

// How often the calling thread looks for a pending signal while a job runs.
constexpr auto kSignalPoll = std::chrono::milliseconds(50);

// Run job(cancel) on a worker thread with the GIL released; every kSignalPoll the calling
// thread takes the GIL and runs Python's signal handlers. A handler that raises (Ctrl-C:
// KeyboardInterrupt) sets cancel, waits for the job to notice it, and re-raises. The job's own
// exception is re-thrown here.
template <class R, class Job>
R interruptible(Job&& job) {
  std::atomic<bool> cancel{false};
  std::mutex mu;
  std::condition_variable cv;
  bool done = false;
  std::optional<R> result;
  std::exception_ptr error;
  std::thread worker([&] {
    try {
      result.emplace(job(cancel));
    } catch (...) {
      error = std::current_exception();
    }
    std::lock_guard<std::mutex> lock(mu);
    done = true;
    cv.notify_all();
  });
  for (;;) {
    {
      py::gil_scoped_release release;
      std::unique_lock<std::mutex> lock(mu);
      if (cv.wait_for(lock, kSignalPoll, [&] { return done; })) break;
    }
    if (PyErr_CheckSignals() != 0) {
      cancel = true;
      {
        py::gil_scoped_release release;
        worker.join();
      }
      throw py::error_already_set();
    }
  }
  worker.join();
  if (error) std::rethrow_exception(error);
  return std::move(*result);
}

json parse_json(const std::string& text, const std::string& where) { return parse_record_text(text, where); }

// The record's "dim" (2 or 3), FormatError otherwise.
int record_dim(const json& rec) {
  if (!rec.is_object() || !rec.contains("dim") || !rec["dim"].is_number_integer())
    throw FormatError("record: field 'dim' missing or not an integer");
  const int d = rec["dim"].get<int>();
  if (d != 2 && d != 3) throw FormatError("record: dim must be 2 or 3, got " + std::to_string(d));
  return d;
}

void require_dim(int dim) {
  if (dim != 2 && dim != 3) throw InvalidArgument("dim must be 2 or 3, got " + std::to_string(dim));
}

// Protocol-1 params from the finisher's name and keyword params (a JSON object of
// Protocol1Params fields; "ipopt" holds IpoptOnsetParams): unknown or bad fields throw,
// naming the field.
OnsetFinderParams finder_params(const std::string& finish, const std::string& params_text) {
  OnsetFinderParams fp;
  fp.method = onset_method_from_string(finish);
  if (fp.method == OnsetMethod::FireBisection) fp.protocol.finish = Finish::Bisection;
  json kw = parse_json(params_text, "params");
  if (kw.contains("ipopt")) {
    params_from_json(fp.ipopt, kw["ipopt"], "ipopt");
    kw.erase("ipopt");
  }
  params_from_json(fp.protocol, kw, "params");
  fp.validate();
  return fp;
}

void require_seeds(const std::vector<std::uint64_t>& seeds) {
  for (const auto s : seeds)
    if (s > static_cast<std::uint64_t>(std::numeric_limits<long long>::max()))
      throw InvalidArgument("seeds must be in [0, 2^63), got " + std::to_string(s));
}

// One seed's outcome: (seed, certified, record text or the failure's reason).
using SeedResult = std::tuple<std::uint64_t, bool, std::string>;

// Seeds in blocks of this many: cancel is checked between seeds, and a cancelled run skips the
// rest of its block only (not a pass over every remaining seed).
constexpr std::size_t kSeedBlock = 256;

// Each seed's result from one(seed), in seed order, on `threads` workers; stops early when
// cancel is set (the results so far are dropped by the caller, which raises).
template <class One>
std::vector<SeedResult> seed_blocks(const std::vector<std::uint64_t>& seeds, int threads,
                                    const std::atomic<bool>& cancel, One&& one) {
  std::vector<SeedResult> out;
  out.reserve(seeds.size());
  for (std::size_t base = 0; base < seeds.size() && !cancel; base += kSeedBlock) {
    const std::size_t n = std::min(kSeedBlock, seeds.size() - base);
    run_ordered(
        static_cast<long>(n), threads,
        [&](long k) -> std::optional<SeedResult> {
          if (cancel) return std::nullopt;
          return one(seeds[base + k]);
        },
        [&](long, std::optional<SeedResult> r) {
          if (r) out.push_back(std::move(*r));
        });
  }
  return out;
}

template <int D>
std::vector<SeedResult> jam_d(int n, double gamma, const std::vector<std::uint64_t>& seeds,
                              const OnsetFinderParams& fp, bool trajectory, int threads,
                              const std::atomic<bool>& cancel) {
  const json params = jam_provenance_params(fp);
  return seed_blocks(seeds, threads, cancel, [&](std::uint64_t seed) {
    auto r = jam_seed<D>(n, gamma, seed, fp, params);
    if (r.status != OnsetStatus::Certified) return SeedResult{seed, false, r.reason};
    return SeedResult{seed, true, jam_record(r, fp, trajectory).dump()};
  });
}

std::vector<SeedResult> jam(int n, double gamma, const std::vector<std::uint64_t>& seeds,
                            const std::string& finish, int dim, int threads, bool trajectory,
                            const std::string& params_text) {
  require_dim(dim);
  validate_particle_count(n);
  if (!std::isfinite(gamma) || std::abs(gamma) > kMaxAbsGamma)
    throw InvalidArgument("gamma must be a finite number with |gamma| <= 1e3, got " + std::to_string(gamma));
  if (threads < 1 || threads > 256)
    throw InvalidArgument("threads must be in [1, 256], got " + std::to_string(threads));
  require_seeds(seeds);
  const OnsetFinderParams fp = finder_params(finish, params_text);
  gamma += 0.0;  // -0 is stored as 0, as the CLI does
  return interruptible<std::vector<SeedResult>>([&](const std::atomic<bool>& cancel) {
    return dim == 2 ? jam_d<2>(n, gamma, seeds, fp, trajectory, threads, cancel)
                    : jam_d<3>(n, gamma, seeds, fp, trajectory, threads, cancel);
  });
}

template <int D>
std::vector<SeedResult> shear_d(int n, double phi, const std::vector<std::uint64_t>& seeds,
                                const Protocol2Params& p, int threads, const std::atomic<bool>& cancel) {
  const json params = params_to_json(p);
  return seed_blocks(seeds, threads, cancel, [&](std::uint64_t seed) {
    auto r = shear_seed<D>(n, phi, seed, p, params);
    if (r.status == Protocol2Status::Jammed) return SeedResult{seed, true, to_json(r.packing).dump()};
    // not jammed by shear: the status by name (jammed-by-compression, not-jammed-by-gamma-max,
    // ...), and the reason of a failure
    std::string why = to_string(r.status);
    if (!r.reason.empty()) why += ": " + r.reason;
    return SeedResult{seed, false, why};
  });
}

std::vector<SeedResult> shear(int n, double phi, const std::vector<std::uint64_t>& seeds, bool pure, int dim,
                              int threads, const std::string& params_text) {
  require_dim(dim);
  validate_particle_count(n);
  if (threads < 1 || threads > 256)
    throw InvalidArgument("threads must be in [1, 256], got " + std::to_string(threads));
  require_seeds(seeds);
  Protocol2Params p;
  if (pure) p.deformation = Deformation::PureShear;
  params_from_json(p, parse_json(params_text, "params"), "params");
  p.validate();
  if (!(std::isfinite(phi) && phi > p.compression.phi0 && phi < 1.0))
    throw InvalidArgument("phi must be in (phi0 = " + std::to_string(p.compression.phi0) + ", 1), got " +
                          std::to_string(phi));
  return interruptible<std::vector<SeedResult>>([&](const std::atomic<bool>& cancel) {
    return dim == 2 ? shear_d<2>(n, phi, seeds, p, threads, cancel)
                    : shear_d<3>(n, phi, seeds, p, threads, cancel);
  });
}

py::dict check(const std::string& text) {
  const json rec = parse_json(text, "record");
  CheckReport r;
  {
    py::gil_scoped_release release;
    r = record_dim(rec) == 2 ? check_packing<2>(rec) : check_packing<3>(rec);
  }
  py::dict d;
  d["ok"] = r.ok;
  d["certified"] = r.certified;
  d["problems"] = r.problems;
  d["phi"] = r.phi;
  d["network_key"] = r.network_key;
  return d;
}

std::string relax(const std::string& text, const std::string& params_text) {
  const json rec = parse_json(text, "record");
  FireParams fp;
  params_from_json(fp, parse_json(params_text, "params"), "params");
  py::gil_scoped_release release;
  return (record_dim(rec) == 2 ? relax_record<2>(rec, fp) : relax_record<3>(rec, fp)).dump();
}

// The canonical text of a record: parsed strictly and dumped as the CLI dumps records.
std::string canonical(const std::string& text) { return parse_json(text, "record").dump(); }

// A configuration from arrays: positions (N, D) Cartesian, diameters (N), gamma, L. The
// library's diameter scale a is the smallest diameter, shat_i = d_i / a (any diameters).
template <int D>
Configuration<D> configuration(const py::array_t<double, py::array::c_style | py::array::forcecast>& pos,
                               const py::array_t<double, py::array::c_style | py::array::forcecast>& diam,
                               double gamma, double L) {
  if (pos.ndim() != 2 || pos.shape(1) != D)
    throw InvalidArgument("positions must have shape (N, " + std::to_string(D) + ")");
  const auto N = static_cast<int>(pos.shape(0));
  if (diam.ndim() != 1 || diam.shape(0) != N)
    throw InvalidArgument("diameters must have shape (N,) with N = " + std::to_string(N));
  if (N < 1 || N > kMaxParticles) throw InvalidArgument("N must be in [1, 1024], got " + std::to_string(N));
  if (!std::isfinite(gamma) || std::abs(gamma) > kMaxAbsGamma)
    throw InvalidArgument("gamma must be finite, |gamma| <= 1e3");
  if (!(std::isfinite(L) && L > 0)) throw InvalidArgument("L must be finite and > 0");
  Configuration<D> c;
  c.L = L;
  c.gamma = gamma;
  const auto p = pos.unchecked<2>();
  const auto d = diam.unchecked<1>();
  double dmin = INFINITY;
  for (int i = 0; i < N; ++i) {
    if (!(std::isfinite(d(i)) && d(i) > 0)) throw InvalidArgument("diameters must be finite and > 0");
    dmin = std::min(dmin, d(i));
  }
  c.a = dmin;
  for (int i = 0; i < N; ++i) {
    c.shat.push_back(d(i) / dmin);
    Vec<D> x;
    for (int k = 0; k < D; ++k) {
      if (!std::isfinite(p(i, k))) throw InvalidArgument("positions must be finite");
      x[k] = p(i, k);
    }
    c.x.push_back(x);
  }
  return c;
}

template <int D>
PairList<D> pairs_of(const Configuration<D>& c) {
  PairList<D> pl;
  pl.build(c.cell(), c.x, c.shat, c.a, 0.1 * c.a);  // any skin >= 0 lists every overlapping pair
  return pl;
}

// CSR arrays (data, indices, indptr, shape) of a sparse matrix.
py::tuple csr(const Eigen::SparseMatrix<double>& m) {
  Eigen::SparseMatrix<double, Eigen::RowMajor> r = m;
  r.makeCompressed();
  py::array_t<double> data(r.nonZeros());
  py::array_t<std::int64_t> indices(r.nonZeros()), indptr(r.rows() + 1);
  std::copy(r.valuePtr(), r.valuePtr() + r.nonZeros(), data.mutable_data());
  std::copy(r.innerIndexPtr(), r.innerIndexPtr() + r.nonZeros(), indices.mutable_data());
  std::copy(r.outerIndexPtr(), r.outerIndexPtr() + r.rows() + 1, indptr.mutable_data());
  return py::make_tuple(data, indices, indptr, py::make_tuple(r.rows(), r.cols()));
}

template <int D>
py::tuple energy_d(const Configuration<D>& c) {
  std::vector<Vec<D>> g;
  const double v = energy_gradient<D>(pairs_of(c), c.x, c.a, &g);
  py::array_t<double> grad({static_cast<py::ssize_t>(c.N()), static_cast<py::ssize_t>(D)});
  auto w = grad.mutable_unchecked<2>();
  for (int i = 0; i < c.N(); ++i)
    for (int k = 0; k < D; ++k) w(i, k) = g[i][k];
  return py::make_tuple(v, grad);
}

py::tuple energy(const py::array_t<double, py::array::c_style | py::array::forcecast>& pos,
                 const py::array_t<double, py::array::c_style | py::array::forcecast>& diam, double gamma,
                 double L) {
  if (pos.ndim() == 2 && pos.shape(1) == 3) return energy_d<3>(configuration<3>(pos, diam, gamma, L));
  return energy_d<2>(configuration<2>(pos, diam, gamma, L));
}

py::tuple hessian(const py::array_t<double, py::array::c_style | py::array::forcecast>& pos,
                  const py::array_t<double, py::array::c_style | py::array::forcecast>& diam, double gamma,
                  double L) {
  if (pos.ndim() == 2 && pos.shape(1) == 3) {
    const auto c = configuration<3>(pos, diam, gamma, L);
    return csr(jamfam::hessian<3>(pairs_of(c), c.x, c.a));
  }
  const auto c = configuration<2>(pos, diam, gamma, L);
  return csr(jamfam::hessian<2>(pairs_of(c), c.x, c.a));
}

// The rigidity (contact) matrix of a record's backbone contacts, dg_c/dx over every particle's
// coordinates (column D i + k; rattler columns empty), rows in the record's contact order.
template <int D>
py::tuple contact_matrix_d(const json& rec) {
  const Packing<D> pk = packing_from_json<D>(rec);
  ContactNetwork<D> net;
  net.N = pk.cfg.N();
  net.contacts = pk.contacts;
  net.rattler.assign(net.N, 0);
  for (const int r : pk.rattlers) net.rattler[r] = 1;
  const ContactSystem<D> sys(net, pk.cfg.shat);
  const Eigen::SparseMatrix<double> bb = sys.rigidity_matrix(pk.cfg.cell(), pk.cfg.x);
  const std::vector<int> backbone = net.backbone();
  std::vector<Eigen::Triplet<double>> t;
  for (int col = 0; col < bb.outerSize(); ++col)
    for (Eigen::SparseMatrix<double>::InnerIterator it(bb, col); it; ++it)
      t.emplace_back(static_cast<int>(it.row()), D * backbone[col / D] + col % D, it.value());
  Eigen::SparseMatrix<double> full(bb.rows(), D * net.N);
  full.setFromTriplets(t.begin(), t.end());
  return csr(full);
}

py::tuple contact_matrix(const std::string& text) {
  const json rec = parse_json(text, "record");
  return record_dim(rec) == 2 ? contact_matrix_d<2>(rec) : contact_matrix_d<3>(rec);
}

// The contacts a configuration's positions show (pairs within the touch tolerance kTouchTol
// of contact, rattlers removed recursively), as read_network reads a family's vertex: a list of
// (i, j, image). No forces: at a family's end the network is not isostatic (a vertex is
// hyperstatic by one contact, its forces a one-parameter family).
template <int D>
py::list touching_d(const json& rec) {
  const ContactNetwork<D> net = read_network(configuration_from_json<D>(rec), ContactParams{kTouchTol});
  py::list out;
  for (const auto& c : net.contacts) {
    py::list image;
    for (int k = 0; k < D; ++k) image.append(c.n[k]);
    out.append(py::make_tuple(c.i, c.j, image));
  }
  return out;
}

py::list touching(const std::string& text) {
  const json rec = parse_json(text, "record");
  return record_dim(rec) == 2 ? touching_d<2>(rec) : touching_d<3>(rec);
}

// The family through a certified record, as plain data for the Python layer.
py::dict trace(const std::string& text, const std::string& params_text) {
  const json rec = parse_json(text, "record");
  const int dim = record_dim(rec);
  TraceParams tp;
  params_from_json(tp.continuation, parse_json(params_text, "params"), "params");
  tp.validate();
  const RederiveParams rp = rederive_params(rec);
  const FamilyRecord f = interruptible<FamilyRecord>([&](const std::atomic<bool>&) {
    return dim == 2 ? trace_family<2>(configuration_from_json<2>(rec), tp.continuation, rp)
                    : trace_family<3>(configuration_from_json<3>(rec), tp.continuation, rp);
  });
  py::array_t<double> pts({static_cast<py::ssize_t>(f.points.size()), static_cast<py::ssize_t>(7)});
  auto w = pts.mutable_unchecked<2>();
  for (std::size_t i = 0; i < f.points.size(); ++i) {
    const auto& q = f.points[i];
    const double row[7] = {q.gamma, q.phi, q.dphi_dgamma, q.sxy_over_p, q.tau_over_p, q.min_force, q.min_gap};
    for (int k = 0; k < 7; ++k) w(static_cast<py::ssize_t>(i), k) = row[k];
  }
  py::list links;
  for (const auto& l : f.links)
    links.append(py::make_tuple(l.side, l.gamma, l.network_key, l.direction, l.is_self));
  py::list wkeys;
  for (const auto& k : f.window_keys) wkeys.append(py::make_tuple(k.k, k.network_key));
  py::dict d;
  d["network_key"] = f.network_key;
  d["points"] = pts;
  d["gamma_min"] = f.gamma_min;
  d["gamma_max"] = f.gamma_max;
  d["end_low"] = f.end_low;
  d["end_high"] = f.end_high;
  d["detail_low"] = f.detail_low;
  d["detail_high"] = f.detail_high;
  d["end_low_record"] = f.end_low_record;
  d["end_high_record"] = f.end_high_record;
  d["links"] = links;
  d["window_keys"] = wkeys;
  d["fit_ok"] = f.fit_ok;
  d["A"] = f.A;
  d["gamma0"] = f.gamma0;
  d["phi0"] = f.phi0;
  d["fit_rms"] = f.fit_rms;
  d["sigma_A"] = f.sigma_A;
  d["sigma_gamma0"] = f.sigma_gamma0;
  d["sigma_phi0"] = f.sigma_phi0;
  d["mirror_key"] = f.mirror_key;
  d["params"] = f.params;
  return d;
}

// The resolved defaults of a solver's Params, as JSON text (what records state).
std::string defaults(const std::string& which) {
  if (which == "jam") return params_to_json(Protocol1Params{}).dump();
  if (which == "ipopt") return params_to_json(IpoptOnsetParams{}).dump();
  if (which == "shear") return params_to_json(Protocol2Params{}).dump();
  if (which == "relax") return params_to_json(FireParams{}).dump();
  if (which == "trace") return params_to_json(ContinuationParams{}).dump();
  throw InvalidArgument("defaults: unknown solver '" + which + "' (jam, ipopt, shear, relax, trace)");
}

}  // namespace
}  // namespace jamfam::python

PYBIND11_MODULE(_jamfam, m) {
  using namespace jamfam::python;
  m.doc() = "jamfam's compiled core; use the package `jamfam`, which documents every function.";
  m.attr("version") = JAMFAM_VERSION;
  static py::exception<jamfam::NumericError> numeric_error(m, "NumericError", PyExc_RuntimeError);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const jamfam::InvalidArgument& e) {
      PyErr_SetString(PyExc_ValueError, jamfam::bounded_message(e.what()).c_str());
    } catch (const jamfam::FormatError& e) {
      PyErr_SetString(PyExc_ValueError, jamfam::bounded_message(e.what()).c_str());
    } catch (const jamfam::IoError& e) {
      PyErr_SetString(PyExc_OSError, jamfam::bounded_message(e.what()).c_str());
    } catch (const jamfam::NumericError& e) {
      numeric_error(jamfam::bounded_message(e.what()).c_str());
    }
  });
  m.def("jam", &jam, py::arg("n"), py::arg("gamma"), py::arg("seeds"), py::arg("finish"), py::arg("dim"),
        py::arg("threads"), py::arg("trajectory"), py::arg("params"));
  m.def("shear", &shear, py::arg("n"), py::arg("phi"), py::arg("seeds"), py::arg("pure"), py::arg("dim"),
        py::arg("threads"), py::arg("params"));
  m.def("check", &check, py::arg("record"));
  m.def("relax", &relax, py::arg("record"), py::arg("params"));
  m.def("canonical", &canonical, py::arg("record"));
  m.def("energy", &energy, py::arg("positions"), py::arg("diameters"), py::arg("gamma"), py::arg("L"));
  m.def("hessian", &hessian, py::arg("positions"), py::arg("diameters"), py::arg("gamma"), py::arg("L"));
  m.def("contact_matrix", &contact_matrix, py::arg("record"));
  m.def("touching", &touching, py::arg("record"));
  m.def("trace", &trace, py::arg("record"), py::arg("params"));
  m.def("defaults", &defaults, py::arg("which"));
}
