// Square sparse LU by UMFPACK (SuiteSparse), split as analyse / factorise / solve so that
// the symbolic analysis is reused while the sparsity pattern holds (the continuation and
// the Newton iterations on one contact network keep the pattern).
#pragma once
#include <Eigen/Sparse>
#include <memory>
#include <string>

namespace jamfam {

enum class LuStatus { Ok, Singular, NotAnalysed, Failed };

// Backends, both SuiteSparse: UMFPACK (multifrontal; the general default) and KLU (made for
// many refactorisations of small sparse matrices with one pattern: the continuation's case;
// refactorise() keeps KLU's pivot order). bench/bench_families measures both.
enum class LuBackend { Umfpack, Klu };
std::string to_string(LuBackend b);                      // "umfpack" | "klu"
LuBackend lu_backend_from_string(const std::string& s);  // InvalidArgument otherwise

// KLU refactorises with the pivot order of its first factorisation while the reciprocal
// condition estimate stays above this; below it the old pivots may be unstable, and it
// factorises afresh (partial pivoting). 1e-12 keeps ~4 digits of a 1e-16 solve.
inline constexpr double kKluRefactorRcondMin = 1e-12;

class SparseLU {
 public:
  explicit SparseLU(LuBackend backend = LuBackend::Umfpack);
  ~SparseLU();
  SparseLU(const SparseLU&) = delete;
  SparseLU& operator=(const SparseLU&) = delete;

  // Symbolic analysis of A's pattern (A compressed, column-major, square).
  LuStatus analyse(const Eigen::SparseMatrix<double>& A);
  // Numeric factorisation; A must have the pattern given to analyse().
  LuStatus factorise(const Eigen::SparseMatrix<double>& A);
  // Solve A x = b (transpose = false) or A^T x = b (transpose = true).
  LuStatus solve(const Eigen::VectorXd& b, Eigen::VectorXd& x, bool transpose = false) const;
  // Reciprocal condition estimate from the last factorisation (UMFPACK's RCOND).
  double rcond() const { return rcond_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  double rcond_ = 0.0;
  LuBackend backend_;
};

}  // namespace jamfam
