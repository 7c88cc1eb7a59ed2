// Linear algebra for the Newton and continuation solves (issue 6): the square contact
// Jacobian J of certified onsets, N = 6 ... 512, solved by
//   dense-lu      Eigen PartialPivLU on the dense J (factorise + solve),
//   umfpack       SuiteSparse UMFPACK, analyse + factorise + solve, and refactorise + solve
//                 (the pattern reused, as in Newton and continuation),
//   klu           SuiteSparse KLU, the same two timings,
//   spqr          SuiteSparse SPQR (sparse QR; also gives the rank),
//   cholmod-ne    CHOLMOD on the normal equations J^T J (SPD; squares the condition number).
// Prints the median wall time of each over repeats and the relative residual |J x - b|/|b|.
//
// usage: bench_linalg OUT.csv [REPEATS] [N...]
#include <Eigen/CholmodSupport>
#include <Eigen/Dense>
#include <Eigen/SPQRSupport>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <functional>
#include <vector>

#include "bench_args.hpp"
#include "jamfam/geometry/model.hpp"
#include "jamfam/network/network.hpp"
#include "jamfam/protocols/protocol.hpp"
#include "jamfam/network/sparse_lu.hpp"

using namespace jamfam;

namespace {
double median_us(int reps, const std::function<void()>& f) {
  std::vector<double> t;
  for (int r = 0; r < reps; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    f();
    t.push_back(std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}
}  // namespace

int main(int argc, char** argv) {
  const auto args =
      bench::parse_args(argc, argv, "bench_linalg", "REPEATS", 21, {6, 16, 32, 64, 128, 256, 512});
  const int reps = args.count;
  const std::vector<int>& Ns = args.Ns;
  std::ofstream out(args.out);
  out << "N,unknowns,nnz,method,median_us,rel_residual\n";
  for (int N : Ns) {
    Protocol1Result<2> r;
    for (std::uint64_t seed = 0; seed < 50 && !r.certified; ++seed)
      r = protocol1<2>(N, 0.1, seed, Protocol1Params{});
    if (!r.certified) continue;
    const ContactSystem<2> sys(r.onset.net, r.onset.cfg.shat);
    const Eigen::SparseMatrix<double> J = sys.jacobian(r.onset.cfg.cell(), r.onset.cfg.x, r.onset.cfg.a);
    const Eigen::VectorXd b = Eigen::VectorXd::LinSpaced(J.rows(), 1.0, 2.0);
    auto emit = [&](const char* m, double us, const Eigen::VectorXd& x) {
      const double res = (J * x - b).norm() / b.norm();
      char buf[200];
      std::snprintf(buf, sizeof buf, "%d,%d,%d,%s,%.4g,%.3g\n", N, static_cast<int>(J.rows()),
                    static_cast<int>(J.nonZeros()), m, us, res);
      out << buf;
      std::fputs(buf, stdout);
    };
    Eigen::VectorXd x;
    {
      const Eigen::MatrixXd Jd(J);
      emit("dense-lu", median_us(reps, [&] { x = Jd.partialPivLu().solve(b); }), x);
    }
    for (auto [name, be] : {std::pair{"umfpack", LuBackend::Umfpack}, std::pair{"klu", LuBackend::Klu}}) {
      emit((std::string(name) + "-full").c_str(),
           median_us(reps,
                     [&] {
                       SparseLU lu(be);
                       lu.analyse(J);
                       lu.factorise(J);
                       lu.solve(b, x);
                     }),
           x);
      SparseLU lu(be);
      lu.analyse(J);
      lu.factorise(J);
      emit((std::string(name) + "-refactor").c_str(),
           median_us(reps,
                     [&] {
                       lu.factorise(J);
                       lu.solve(b, x);
                     }),
           x);
    }
    emit("spqr",
         median_us(reps,
                   [&] {
                     Eigen::SPQR<Eigen::SparseMatrix<double>> qr(J);
                     x = qr.solve(b);
                   }),
         x);
    {
      const Eigen::SparseMatrix<double> JtJ = J.transpose() * J;
      const Eigen::VectorXd Jtb = J.transpose() * b;
      emit("cholmod-ne",
           median_us(reps,
                     [&] {
                       Eigen::CholmodDecomposition<Eigen::SparseMatrix<double>> ch(JtJ);
                       x = ch.solve(Jtb);
                     }),
           x);
    }
  }
  return 0;
}
