/* ----------------------------------------------------------------------
   sinternet: preconditioned conjugate gradients (see cg_solver.h).

   The loops work on plain restrict pointers so that they stay in registers
   and vectorise; the reductions use '#pragma omp simd' (-fopenmp-simd):
   partial sums in the SIMD lanes, so dot products differ from sequential
   sums by round-off only.

   This file is part of sinternet, distributed under the GNU General Public
   License version 2 or later (see LICENSE).
------------------------------------------------------------------------- */

#include "cg_solver.h"

#include <cmath>

using namespace SinterCG;

namespace {
bool is_finite(double value)
{
  return std::isfinite(value);
}

Result failure(Status status, int iter, double rn2, double value)
{
  Result res;
  res.status = status;
  res.iter = iter;
  res.rn2 = rn2;
  res.value = value;
  return res;
}

// the smallest residual of the first and of the second half of the iteration budget
struct HalfMinima {
  int half;
  double first = INFINITY, second = INFINITY;
  void add(int iter, double rn2)
  {
    double &m = iter <= half ? first : second;
    m = std::fmin(m, rn2);
  }
  Result at_maxiter(int iter, double rn2) const
  {
    Result res = failure(Status::MAXITER, iter, rn2, 0.0);
    res.rn2_first_half = first;
    res.rn2_second_half = second;
    return res;
  }
};
}    // namespace

/* ---------------------------------------------------------------------- */

Result SinterCG::chronopoulos_gear(const Operator &op, const Reduce &sum, Vectors &v, double target,
                                   int maxiter, int iter)
{
  const int n = v.n;
  double *__restrict const X = v.x;
  double *__restrict const R = v.r;
  double *__restrict const U = v.u;
  double *__restrict const W = v.w;
  double *__restrict const P = v.p;
  double *__restrict const S = v.s;
  const double *__restrict const Z = v.z;
  const double *__restrict const Wt = v.wt;

  double gamma_old = 0.0, step_old = 0.0, rn2 = 0.0;
  bool first = true;
  HalfMinima minima{maxiter / 2};
  // u = M^-1 r and the two sums that need only r and u: r.W r and r.u
  double s0 = 0.0, s1 = 0.0;
#pragma omp simd reduction(+ : s0, s1)
  for (int k = 0; k < n; k++) {
    P[k] = S[k] = 0.0;
    const double r = R[k], u = Z[k] * r;
    U[k] = u;
    s0 += Wt[k] * r * r;
    s1 += r * u;
  }
  while (true) {
    const double s2 = op(U, W);    // w = C u, and u.C u
    const double local[3] = {s0, s1, s2};
    double global[3];
    sum(local, global, 3);
    rn2 = global[0];
    const double gamma = global[1], delta = global[2];
    if (!is_finite(rn2)) return failure(Status::NOT_FINITE, iter, rn2, rn2);
    if (!is_finite(delta)) return failure(Status::NOT_FINITE, iter, rn2, delta);
    if (std::sqrt(rn2) <= target) return failure(Status::CONVERGED, iter, rn2, 0.0);
    minima.add(iter, rn2);
    if (iter >= maxiter) return minima.at_maxiter(iter, rn2);
    iter++;
    const double beta = first ? 0.0 : gamma / gamma_old;
    const double eta = first ? delta : delta - beta * gamma / step_old;
    if (!(eta > 0.0)) return failure(Status::BREAKDOWN, iter, rn2, eta);
    if (!(gamma > 0.0)) return failure(Status::BREAKDOWN, iter, rn2, gamma);
    const double step = gamma / eta;
    // one pass: p = u + beta p, s = w + beta s, x += step p, r -= step s, and already the
    // next u = M^-1 r with its sums r.W r and r.u
    s0 = s1 = 0.0;
#pragma omp simd reduction(+ : s0, s1)
    for (int k = 0; k < n; k++) {
      const double p = U[k] + beta * P[k];
      const double s = W[k] + beta * S[k];
      P[k] = p;
      S[k] = s;
      X[k] += step * p;
      const double r = R[k] - step * s, u = Z[k] * r;
      R[k] = r;
      U[k] = u;
      s0 += Wt[k] * r * r;
      s1 += r * u;
    }
    gamma_old = gamma;
    step_old = step;
    first = false;
  }
}

/* ---------------------------------------------------------------------- */

Result SinterCG::classic(const Operator &op, const Reduce &sum, Vectors &v, double target,
                         int maxiter, int iter, double rn2_start)
{
  const int n = v.n;
  double *__restrict const X = v.x;
  double *__restrict const R = v.r;
  double *__restrict const U = v.u;
  double *__restrict const W = v.w;
  const double *__restrict const Z = v.z;
  const double *__restrict const Wt = v.wt;

  // the direction p lives in u, the vector the operator reads at ghosts; with a general
  // preconditioner its P r goes to the scratch vector p first
  double *__restrict const Q = v.p;
  const bool general = static_cast<bool>(v.apply_pc);
  double rz = 0.0, rn2 = 0.0;
  HalfMinima minima{maxiter / 2};
  {
    if (general) v.apply_pc(R, U);
    double local = 0.0;
#pragma omp simd reduction(+ : local)
    for (int k = 0; k < n; k++) {
      if (!general) U[k] = Z[k] * R[k];
      local += R[k] * U[k];
    }
    sum(&local, &rz, 1);
  }
  double least = rn2_start;    // the least squared residual norm of the solve
  while (iter < maxiter) {
    iter++;
    const double local = op(U, W);    // w = C p, and p.C p
    double pq;
    sum(&local, &pq, 1);
    if (!is_finite(pq)) return failure(Status::NOT_FINITE, iter, rn2, pq);
    if (!(pq > 0.0)) return failure(Status::BREAKDOWN, iter, rn2, pq);
    const double a = rz / pq;
    double s0 = 0.0, s1 = 0.0;
#pragma omp simd reduction(+ : s0, s1)
    for (int k = 0; k < n; k++) {
      X[k] += a * U[k];
      const double r = R[k] - a * W[k];
      R[k] = r;
      s0 += Wt[k] * r * r;
      s1 += Z[k] * r * r;
    }
    if (general) {
      v.apply_pc(R, Q);
      s1 = 0.0;
      for (int k = 0; k < n; k++) s1 += R[k] * Q[k];
    }
    const double locals[2] = {s0, s1};
    double global[2];
    sum(locals, global, 2);
    rn2 = global[0];
    if (!is_finite(rn2)) return failure(Status::NOT_FINITE, iter, rn2, rn2);
    if (std::sqrt(rn2) <= target) return failure(Status::CONVERGED, iter, rn2, 0.0);
    least = std::fmin(least, rn2);
    if (general && rn2 > DIVERGENCE * DIVERGENCE * least)
      return failure(Status::DIVERGED, iter, rn2, std::sqrt(least));
    minima.add(iter, rn2);
    const double beta = global[1] / rz;
    rz = global[1];
    if (general)
      for (int k = 0; k < n; k++) U[k] = Q[k] + beta * U[k];
    else
#pragma omp simd
      for (int k = 0; k < n; k++) U[k] = Z[k] * R[k] + beta * U[k];
  }
  return minima.at_maxiter(iter, rn2);
}

/* ---------------------------------------------------------------------- */

Result SinterCG::solve(const Operator &op, const Reduce &sum, Vectors &v, double target,
                       int maxiter, bool chronopoulos_gear_first, double rn2)
{
  const int n = v.n;
  double *__restrict const R = v.r;
  double *__restrict const W = v.w;
  const double *__restrict const Wt = v.wt;
  const double *__restrict const B = v.b;

  Result res;
  res.rn2 = rn2;
  bool converged = std::sqrt(rn2) <= target;
  bool use_cg_form = chronopoulos_gear_first && !v.apply_pc;
  double last_true = INFINITY;    // the true residual after the previous pass
  int stalls = 0;
  while (!converged) {
    // (re)start from the current residual
    const bool cg_form = use_cg_form;
    res = cg_form ? chronopoulos_gear(op, sum, v, target, maxiter, res.iter)
                  : classic(op, sum, v, target, maxiter, res.iter, res.rn2);
    use_cg_form = false;
    if (res.status == Status::NOT_FINITE || res.status == Status::DIVERGED) return res;
    if (res.status == Status::BREAKDOWN && !cg_form) return res;
    // a restart may follow a converged pass or a Chronopoulos-Gear breakdown (round-off)
    const bool restartable = res.status != Status::MAXITER;
    // the true residual b - C x decides (the recursive one drifts)
    op(v.x, v.w);
#pragma omp simd
    for (int k = 0; k < n; k++) R[k] = Wt[k] != 0.0 ? B[k] - W[k] : 0.0;
    double local = 0.0;
#pragma omp simd reduction(+ : local)
    for (int k = 0; k < n; k++) local += Wt[k] * R[k] * R[k];
    sum(&local, &res.rn2, 1);
    converged = std::sqrt(res.rn2) <= target;
    if (!converged && (res.iter >= maxiter || !restartable)) {
      // (a floor needs a budget long enough to tell it from slow progress)
      const bool floor = res.iter >= STALL_MIN_ITER && res.rn2_first_half < INFINITY &&
          !(res.rn2_second_half < 0.25 * res.rn2_first_half) && res.status == Status::MAXITER;
      res.status = floor ? Status::STALLED : Status::MAXITER;
      return res;
    }
    stalls = res.rn2 > 0.25 * last_true ? stalls + 1 : 0;    // (norms squared: half the norm)
    last_true = res.rn2;
    if (!converged && stalls >= STALL_RESTARTS) {
      res.status = Status::STALLED;
      return res;
    }
  }
  res.status = Status::CONVERGED;
  return res;
}
