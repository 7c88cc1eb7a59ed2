// Positive self-stress over the whole self-stress space of a (possibly hyperstatic) contact
// network: the certificate that a packing with more contacts than the isostatic count is
// jammed (physics.md sec. 4b; issue 15, part 2). Dense linear algebra: hyperstatic networks
// are the small ones (Nc <~ 200).
//
// The P = 1 self-stresses are the solutions f of J^T f = b, with J (Nc x n) the contact
// Jacobian of network.hpp (unknowns: backbone coordinates, the diameter scale a) and b its
// self-stress right-hand side (zero force balance, the a-row fixing the pressure). With J of
// full column rank n they form an affine space f0 + N alpha of dimension k = Nc - n (the
// number of self-stresses, Nc - rank of the rigidity matrix, is k + 1: the pressure-bearing
// one included). One self-stress with a negative component proves nothing; the question is
//     t* = max_alpha min_c (f0 + N alpha)_c,
// a linear programme in k + 1 variables, positive iff some self-stress is strictly positive on
// every contact. It is solved by a log-barrier method (damped Newton on
// -t - mu sum_c log(f_c - t), mu decreasing tenfold to 1e-14 f_mean: t* to Nc 1e-14 f_mean,
// f_mean = the mean |f0|); the forces reported are then the analytic centre
// argmax sum_c log f_c, the unique, basis-independent strictly positive self-stress (an LP
// optimum need not be unique; the centre is, so a re-derivation finds the same forces).
#pragma once
#include <Eigen/Dense>
#include <string>

namespace jamfam {

struct PositiveSelfStress {
  bool full_rank = false;         // J has full column rank (else no P = 1 self-stress is determined)
  int n_self_stresses = 0;        // k + 1 (1 for an isostatic network)
  double t_star = NAN;            // max over self-stresses of the smallest force (P = 1)
  Eigen::VectorXd f;              // the analytic centre if t_star > 0, else the maximiser of t
  double balance_residual = NAN;  // max |J^T f - b|, the forces' own check
};

// J: Nc x n with Nc >= n; b: n. Throws InvalidArgument on mismatched sizes or Nc < n.
PositiveSelfStress positive_self_stress(const Eigen::MatrixXd& J, const Eigen::VectorXd& b);

}  // namespace jamfam
