#include "jamfam/sparse_lu.hpp"

#include <umfpack.h>

#include <vector>

namespace jamfam {

struct SparseLU::Impl {
  void* symbolic = nullptr;
  void* numeric = nullptr;
  Eigen::SparseMatrix<double> A;  // kept for solve (UMFPACK reads Ap, Ai, Ax)
  double control[UMFPACK_CONTROL];
  double info[UMFPACK_INFO];
  Impl() { umfpack_di_defaults(control); }
  void free_numeric() {
    if (numeric) umfpack_di_free_numeric(&numeric);
    numeric = nullptr;
  }
  void free_symbolic() {
    if (symbolic) umfpack_di_free_symbolic(&symbolic);
    symbolic = nullptr;
  }
  ~Impl() {
    free_numeric();
    free_symbolic();
  }
};

SparseLU::SparseLU() : impl_(std::make_unique<Impl>()) {}
SparseLU::~SparseLU() = default;

LuStatus SparseLU::analyse(const Eigen::SparseMatrix<double>& A) {
  impl_->free_numeric();
  impl_->free_symbolic();
  impl_->A = A;
  impl_->A.makeCompressed();
  const auto& M = impl_->A;
  const int st = umfpack_di_symbolic(static_cast<int>(M.rows()), static_cast<int>(M.cols()),
                                     M.outerIndexPtr(), M.innerIndexPtr(), M.valuePtr(),
                                     &impl_->symbolic, impl_->control, impl_->info);
  return st == UMFPACK_OK ? LuStatus::Ok : LuStatus::Failed;
}

LuStatus SparseLU::factorise(const Eigen::SparseMatrix<double>& A) {
  if (!impl_->symbolic) return LuStatus::NotAnalysed;
  impl_->free_numeric();
  impl_->A = A;
  impl_->A.makeCompressed();
  const auto& M = impl_->A;
  const int st = umfpack_di_numeric(M.outerIndexPtr(), M.innerIndexPtr(), M.valuePtr(),
                                    impl_->symbolic, &impl_->numeric, impl_->control, impl_->info);
  rcond_ = impl_->info[UMFPACK_RCOND];
  if (st == UMFPACK_WARNING_singular_matrix) return LuStatus::Singular;
  return st == UMFPACK_OK ? LuStatus::Ok : LuStatus::Failed;
}

LuStatus SparseLU::solve(const Eigen::VectorXd& b, Eigen::VectorXd& x, bool transpose) const {
  if (!impl_->numeric) return LuStatus::NotAnalysed;
  const auto& M = impl_->A;
  x.resize(b.size());
  double info[UMFPACK_INFO];
  const int st = umfpack_di_solve(transpose ? UMFPACK_At : UMFPACK_A, M.outerIndexPtr(),
                                  M.innerIndexPtr(), M.valuePtr(), x.data(), b.data(),
                                  impl_->numeric, impl_->control, info);
  if (st == UMFPACK_WARNING_singular_matrix) return LuStatus::Singular;
  return st == UMFPACK_OK ? LuStatus::Ok : LuStatus::Failed;
}

}  // namespace jamfam
