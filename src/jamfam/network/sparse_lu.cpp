#include "jamfam/network/sparse_lu.hpp"

#include <klu.h>
#include <umfpack.h>

#include <vector>

#include "jamfam/base/errors.hpp"

namespace jamfam {

std::string to_string(LuBackend b) { return b == LuBackend::Klu ? "klu" : "umfpack"; }
LuBackend lu_backend_from_string(const std::string& s) {
  if (s == "klu") return LuBackend::Klu;
  if (s == "umfpack") return LuBackend::Umfpack;
  throw InvalidArgument("lu must be 'klu' or 'umfpack', got '" + s + "'");
}

struct SparseLU::Impl {
  void* symbolic = nullptr;
  void* numeric = nullptr;
  klu_common klu;
  klu_symbolic* ksym = nullptr;
  klu_numeric* knum = nullptr;
  Eigen::SparseMatrix<double> A;  // kept for solve (UMFPACK reads Ap, Ai, Ax)
  double control[UMFPACK_CONTROL];
  double info[UMFPACK_INFO];
  Impl() {
    umfpack_di_defaults(control);
    klu_defaults(&klu);
    klu.tol = 1.0;  // strict partial pivoting (default 1e-3 left residuals ~4e-13 at N = 32; bench_linalg)
  }
  void free_numeric() {
    if (numeric) umfpack_di_free_numeric(&numeric);
    numeric = nullptr;
    if (knum) klu_free_numeric(&knum, &klu);
    knum = nullptr;
  }
  void free_symbolic() {
    if (symbolic) umfpack_di_free_symbolic(&symbolic);
    symbolic = nullptr;
    if (ksym) klu_free_symbolic(&ksym, &klu);
    ksym = nullptr;
  }
  ~Impl() {
    free_numeric();
    free_symbolic();
  }
  void free_klu() {
    if (knum) klu_free_numeric(&knum, &klu);
    if (ksym) klu_free_symbolic(&ksym, &klu);
    knum = nullptr, ksym = nullptr;
  }
};

SparseLU::SparseLU(LuBackend backend) : impl_(std::make_unique<Impl>()), backend_(backend) {}
SparseLU::~SparseLU() = default;

LuStatus SparseLU::analyse(const Eigen::SparseMatrix<double>& A) {
  impl_->free_numeric();
  impl_->free_symbolic();
  impl_->A = A;
  impl_->A.makeCompressed();
  auto& M = impl_->A;
  if (backend_ == LuBackend::Klu) {
    impl_->ksym = klu_analyze(static_cast<int>(M.rows()), M.outerIndexPtr(), M.innerIndexPtr(), &impl_->klu);
    return impl_->ksym ? LuStatus::Ok : LuStatus::Failed;
  }
  const int st =
      umfpack_di_symbolic(static_cast<int>(M.rows()), static_cast<int>(M.cols()), M.outerIndexPtr(),
                          M.innerIndexPtr(), M.valuePtr(), &impl_->symbolic, impl_->control, impl_->info);
  return st == UMFPACK_OK ? LuStatus::Ok : LuStatus::Failed;
}

LuStatus SparseLU::factorise(const Eigen::SparseMatrix<double>& A) {
  if (backend_ == LuBackend::Klu) {
    if (!impl_->ksym) return LuStatus::NotAnalysed;
    impl_->A = A;
    impl_->A.makeCompressed();
    auto& M = impl_->A;
    // Refactorise with the pivot order of the first factorisation while it stays stable.
    bool ok = false;
    if (impl_->knum)
      ok = klu_refactor(M.outerIndexPtr(), M.innerIndexPtr(), M.valuePtr(), impl_->ksym, impl_->knum,
                        &impl_->klu) &&
           klu_rcond(impl_->ksym, impl_->knum, &impl_->klu) && impl_->klu.rcond > kKluRefactorRcondMin;
    if (!ok) {
      if (impl_->knum) klu_free_numeric(&impl_->knum, &impl_->klu);
      impl_->knum = klu_factor(M.outerIndexPtr(), M.innerIndexPtr(), M.valuePtr(), impl_->ksym, &impl_->klu);
      if (!impl_->knum) return impl_->klu.status == KLU_SINGULAR ? LuStatus::Singular : LuStatus::Failed;
      klu_rcond(impl_->ksym, impl_->knum, &impl_->klu);
    }
    rcond_ = impl_->klu.rcond;
    return impl_->klu.status == KLU_SINGULAR ? LuStatus::Singular : LuStatus::Ok;
  }
  if (!impl_->symbolic) return LuStatus::NotAnalysed;
  impl_->free_numeric();
  impl_->A = A;
  impl_->A.makeCompressed();
  const auto& M = impl_->A;
  const int st = umfpack_di_numeric(M.outerIndexPtr(), M.innerIndexPtr(), M.valuePtr(), impl_->symbolic,
                                    &impl_->numeric, impl_->control, impl_->info);
  rcond_ = impl_->info[UMFPACK_RCOND];
  if (st == UMFPACK_WARNING_singular_matrix) return LuStatus::Singular;
  return st == UMFPACK_OK ? LuStatus::Ok : LuStatus::Failed;
}

LuStatus SparseLU::solve(const Eigen::VectorXd& b, Eigen::VectorXd& x, bool transpose) const {
  if (backend_ == LuBackend::Klu) {
    if (!impl_->knum) return LuStatus::NotAnalysed;
    x = b;
    const int n = static_cast<int>(b.size());
    const int ok = transpose ? klu_tsolve(impl_->ksym, impl_->knum, n, 1, x.data(), &impl_->klu)
                             : klu_solve(impl_->ksym, impl_->knum, n, 1, x.data(), &impl_->klu);
    return ok ? LuStatus::Ok : LuStatus::Failed;
  }
  if (!impl_->numeric) return LuStatus::NotAnalysed;
  const auto& M = impl_->A;
  x.resize(b.size());
  double info[UMFPACK_INFO];
  const int st = umfpack_di_solve(transpose ? UMFPACK_At : UMFPACK_A, M.outerIndexPtr(), M.innerIndexPtr(),
                                  M.valuePtr(), x.data(), b.data(), impl_->numeric, impl_->control, info);
  if (st == UMFPACK_WARNING_singular_matrix) return LuStatus::Singular;
  return st == UMFPACK_OK ? LuStatus::Ok : LuStatus::Failed;
}

}  // namespace jamfam
