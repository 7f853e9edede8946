/* -*- c++ -*- ------------------------------------------------------------
   sinternet: preconditioned conjugate gradients over an operator and a
   global reduction (the solver of fix sinter/overdamped).

   The functions know nothing of LAMMPS: the operator (out = C in, with
   whatever communication it needs) and the reduction (global sums of a few
   numbers, MPI_Allreduce in the fix) are callables.  Failures are returned
   as a status with the iteration count and the offending value, so that the
   caller can say what went wrong in its own terms.

   This file is part of sinternet, distributed under the GNU General Public
   License version 2 or later (see LICENSE).
------------------------------------------------------------------------- */

#ifndef SINTERNET_CG_SOLVER_H
#define SINTERNET_CG_SOLVER_H

#include <cmath>
#include <functional>

namespace SinterCG {

// out = C in; in and out are the vectors below (x, u as input; w as output).  Returns this
// rank's share of in.C in, computed as a sum of squares (the curvature: never negative)
using Operator = std::function<double(double *in, double *out)>;
// global[k] = sum over ranks of local[k], k < n
using Reduce = std::function<void(const double *local, double *global, int n)>;

// The vectors of the solve, n entries each (the unknowns of this rank); x and u are read by
// the operator, w is written by it (they may be longer: the operator's ghost entries)
struct Vectors {
  int n;
  double *x;           // solution (increment), starts at 0
  double *r;           // residual, starts at b
  double *u;           // preconditioned residual (classic CG: the search direction)
  double *w;           // C u
  double *p;           // Chronopoulos-Gear: search direction
  double *s;           // Chronopoulos-Gear: C p, by recurrence
  const double *z;     // diagonal preconditioner M^-1 (0: component not solved for)
  const double *wt;    // weights of the residual norm (0: not counted)
  const double *b;     // right-hand side
  // a preconditioner other than the diagonal z (out = P in, n entries; 0 where z is 0):
  // then every pass is classic CG, and p is its scratch vector
  std::function<void(const double *in, double *out)> apply_pc = nullptr;
};

enum class Status {
  CONVERGED,     // the true residual meets the target
  MAXITER,       // iteration limit reached without meeting it
  STALLED,       // restarts from the true residual no longer reduce it (a floor above target)
  BREAKDOWN,     // zero curvature p.Cp along a direction the residual has a part of
  NOT_FINITE,    // NaN or infinity in the iteration
  DIVERGED       // a general preconditioner: the residual grew DIVERGENCE times its least
};

struct Result {
  Status status = Status::CONVERGED;
  int iter = 0;          // iterations done (all passes)
  double rn2 = 0.0;      // squared weighted norm of the (last) residual
  double value = 0.0;    // BREAKDOWN: the offending curvature; NOT_FINITE: the value
  // MAXITER: the smallest squared residual norm over the iterations up to maxiter / 2 and
  // over those after (INFINITY: none); the second no better than a quarter of the first is
  // a floor, and the solve reports STALLED
  double rn2_first_half = INFINITY, rn2_second_half = INFINITY;
};

// One pass of Chronopoulos-Gear CG from the current residual: the iterates of
// preconditioned CG with one operator product and one reduction (of three numbers) per
// iteration.  Stops when the recursive residual norm meets target (status CONVERGED), at
// maxiter total iterations, or on a breakdown.
Result chronopoulos_gear(const Operator &op, const Reduce &sum, Vectors &v, double target,
                         int maxiter, int iter);

// One pass of classic preconditioned CG from the current residual (two reductions per
// iteration, better attainable accuracy).
// (rn2_start: the squared residual norm it starts from, for the divergence test)
Result classic(const Operator &op, const Reduce &sum, Vectors &v, double target, int maxiter,
               int iter, double rn2_start = INFINITY);

// the residual norm a failed solve is judged by: the least it reached if it diverged, else
// its last
inline double failed_norm(const Result &res)
{
  return res.status == Status::DIVERGED ? res.value : std::sqrt(res.rn2);
}

// C x = b from x = 0 (r = b on entry, rn2 its squared weighted norm): a first pass in the
// Chronopoulos-Gear form (if chronopoulos_gear_first), then classic restarts, each checked on
// the true residual b - C x (left in r, 0 where the weight is 0) until it meets target.  A
// non-positive curvature in the Chronopoulos-Gear recurrence is round-off (its curvature is
// a difference): the solve restarts in the classic form, whose curvature is computed
// directly as a sum of squares; only a zero one there is a BREAKDOWN.  When STALL_RESTARTS
// restarts in a row leave the true residual above half of what it was, or the second half of
// maxiter did not halve the residual of the first, it has a floor above target (forces not
// quite in the range of C): STALLED, rn2 that floor.
Result solve(const Operator &op, const Reduce &sum, Vectors &v, double target, int maxiter,
             bool chronopoulos_gear_first, double rn2);
constexpr int STALL_RESTARTS = 3;
// (a general preconditioner, precond factor: a residual norm this many times the least of the
// solve is rounding amplified by the preconditioner, no longer a CG iteration; the caller
// starts the solve again with a better conditioned preconditioner)
constexpr double DIVERGENCE = 1.0e4;
constexpr int STALL_MIN_ITER = 200;    // (the half-budget test: at least this many iterations)

}    // namespace SinterCG

#endif
