/* ----------------------------------------------------------------------
   sinternet: fix sinter/overdamped, the solve of a step or a Newton pass:
   C dV = f by preconditioned CG (solve, assemble_preconditioner, run_cg).
   Member functions of FixSinterOverdamped; the operator is in
   viscous_operator.cpp, the CG variants in cg_solver.cpp, precond factor in
   factor_preconditioner.cpp.  See doc/fix_sinter_overdamped.md.

   This file is part of sinternet, distributed under the GNU General Public
   License version 2 or later (see LICENSE).
------------------------------------------------------------------------- */

#include "fix_sinter_overdamped.h"

#include "atom.h"
#include "comm.h"
#include "error.h"
#include "force.h"
#include "pair_sinter_coble.h"
#include "update.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

using namespace LAMMPS_NS;

namespace {
constexpr int NVEC = SINTER_NVEC;
// the reduction of the residual that a Newton pass's linear solve aims at (inexact Newton;
// the step's first solve goes to tol: measured, an inexact first solve is less accurate)
constexpr double NEWTON_FORCING = 0.1;
// the failed solves with the factor that a warning reports
constexpr int MAX_SHIFT_WARNINGS = 5;
}    // namespace

/* ----------------------------------------------------------------------
   the inertia-free solve C dV = f, V = V0 + dV
------------------------------------------------------------------------- */

void FixSinterOverdamped::solve()
{
  grow();
  if (!newton_pass) {
    factor.new_positions();
    build_links();
    label_clusters();
    if (steps.set.young > 0.0 && !instant.solving) prepare_young(young_dt);
  }
  const double bnorm = assemble_preconditioner();
  // forces that no velocity balances stop the run before the solve (scale: tol times the
  // RMS sintering force of a contact); a net force of rounding size is removed from f
  const double rms_force = bnorm / std::sqrt(std::max(ncontacts, 1.0));
  checks.consistent(unknowns, dinv, groupbit, clusters, tol * rms_force, rms_force, inertia,
                    factor.on ? FactorPreconditioner::LARGE_LAYER_NOTE : "");
  unknowns.load(dinv);
  if (!newton_pass && !instant.solving && steps.set.gaps_implicit())
    keep_state(step_start);    // (start_passes)
  run_cg(bnorm);
  // V = V0 + dV; the force arrays become the true residual (what the pair gives with V)
  unknowns.store(dinv, groupbit);
  clusters.project(inertia, dinv);
  share_velocities();
}

/* ----------------------------------------------------------------------
   with young contacts, on the steps with dump output, at setup (if the
   input has dumps) and after a run (post_run): the velocities that balance
   the forces at these positions with the pair's own law (every contact at
   its c_n now, no gap closing), kept in instant.v for the pair's output
   (compute pair/local: N_s, T_s, dh/dt).  The step's own velocities
   balance the young contacts' mean c_n over the step instead; with the
   pair's c_n of the step's start they leave each young neck a force
   (c_mean - c_now) dh/dt that nothing balances (2 000 discs, the implicit
   setting: 94 % of the necks attractive, against 45 % at the balance).  The
   step then starts from where it was: v, omega, f and torque restored.
------------------------------------------------------------------------- */

void FixSinterOverdamped::solve_instant(const std::vector<double> *from)
{
  std::vector<double> kept;
  keep_state(kept);
  // (from: the state to solve from, as keep_state lays it out; else the current one)
  if (from) {
    restore_state(*from, true);
    share_velocities();
  }
  instant.solving = true;
  solve();
  instant.solving = false;
  instant.at = update->ntimestep;
  const int nall = atom->nlocal + atom->nghost;
  for (int i = 0; i < nall; i++)
    for (int k = 0; k < NVEC; k++) instant.v[i][k] = vsolved[i][k];
  restore_state(kept, true);
  share_velocities();
}

/* ----------------------------------------------------------------------
   the diagonal of C (summed over ranks), the scale of the right-hand side
   sqrt(sum over contacts F_s^2), and the preconditioner in dinv (0 for the
   components that are not unknowns)
------------------------------------------------------------------------- */

double FixSinterOverdamped::assemble_preconditioner()
{
  const int nall = atom->nlocal + atom->nghost;
  // the diagonal collects ghost contributions and is cleared everywhere
  for (int i = 0; i < nall; i++)
    for (int d = 0; d < NVEC; d++) dinv[i][d] = 0.0;
  const double fs2 = op.add_diagonal(dinv);
  if (force->newton_pair) {
    commflag = COMM_ALL;
    comm_array = dinv;
    comm->reverse_comm(this, NVEC);
  }
  double bnorm2;
  MPI_Allreduce(&fs2, &bnorm2, 1, MPI_DOUBLE, MPI_SUM, world);
  last_bnorm = std::sqrt(bnorm2);
  if (factor.on) factor.note_diagonal(dinv, unknowns, groupbit, inertia);
  unknowns.precondition(dinv, groupbit, precond, inertia);
  return last_bnorm;
}

/* ----------------------------------------------------------------------
   CG to ||r||_w <= tol bnorm (forces and torques / R_i, force units).  The
   first pass is Chronopoulos-Gear CG (one global sum per iteration); below
   tol 1e-9, and for the restarts when the true residual misses the target,
   classic CG, whose attainable accuracy is better.  Failures stop the run.
------------------------------------------------------------------------- */

void FixSinterOverdamped::run_cg(double bnorm)
{
  SinterCG::Vectors vec = unknowns.vectors();
  const int nact = vec.n;
  const SinterCG::Reduce allsum = [this](const double *local, double *global, int n) {
    MPI_Allreduce(local, global, n, MPI_DOUBLE, MPI_SUM, world);
  };
  const SinterCG::Operator product = [this](double *in, double *out) {
    return apply(in, out);
  };

  double sum = 0.0, rn2 = 0.0;
  {
    const double *R = vec.r, *Wt = vec.wt;
#pragma omp simd reduction(+ : sum)
    for (int k = 0; k < nact; k++) sum += Wt[k] * R[k] * R[k];
  }
  allsum(&sum, &rn2, 1);
  if (!std::isfinite(rn2) || !std::isfinite(bnorm))
    error->all(FLERR, "Fix sinter/overdamped: NaN or infinite force at step {}", update->ntimestep);
  // a Newton pass of the young contacts (inexact Newton): its linear solve reduces the
  // nonlinear residual by NEWTON_FORCING only (never below tol); the passes end when the
  // nonlinear residual is at tol, so the accuracy is that of exact passes
  const double target = newton_pass ? std::max(tol * bnorm, NEWTON_FORCING * std::sqrt(rn2))
                                    : tol * bnorm;
  const bool chronopoulos_gear = tol >= 1.0e-9;
  int limit = maxiter;
  SinterCG::Result res;
  double best = INFINITY;    // the least residual norm of the failed attempts
  while (true) {
    if (factor.on) limit = factor.prepare(vec, op, unknowns, groupbit, inertia, maxiter);
    res = SinterCG::solve(product, allsum, vec, target, limit, chronopoulos_gear, rn2);
    if (res.status == SinterCG::Status::CONVERGED || !factor.on) break;
    // (the keyword maxiter below the factor's own cap: that is the cause)
    if (res.status == SinterCG::Status::MAXITER && limit < FactorPreconditioner::MAXITER) break;
    // precond factor failed: the same solve again from V0 with a larger shift (the m -> 0
    // limit holds for any shift; a larger one amplifies rounding less, costs more iterations)
    const double failed = factor.shift_in_use();
    best = std::min(best, SinterCG::failed_norm(res));
    if (!factor.raise_shift()) checks.factor_failure(res, bnorm, tol, failed, best);
    shift_raises++;
    if (comm->me == 0 && shift_raises <= MAX_SHIFT_WARNINGS)
      error->warning(FLERR,
                     "Fix sinter/overdamped: precond factor: the solve at step {} {} at shift "
                     "{:g} (relative residual {:.3g} {} after {} iterations: rounding along "
                     "near-mechanisms); shift {:g} for the rest of the step{}, then {:g} "
                     "again{}",
                     update->ntimestep, SolveChecks::failed_as(res), failed,
                     bnorm > 0.0 ? SinterCG::failed_norm(res) / bnorm : 0.0,
                     res.status == SinterCG::Status::DIVERGED ? "at its least" : "at the end",
                     res.iter, factor.shift_in_use(),
                     factor.hold_steps() > 0 ? fmt::format(" and the next {}", factor.hold_steps())
                                             : std::string(),
                     factor.shift,
                     shift_raises == MAX_SHIFT_WARNINGS
                         ? " (further raises are not reported; f_ID[15] is the shift in use)"
                         : "");
    total_iter += res.iter;
    unknowns.load(dinv);
    vec = unknowns.vectors();
  }
  if (res.status != SinterCG::Status::CONVERGED)
    checks.failure(res, bnorm, tol, limit, op, pair->neck_min(), limit < maxiter);
  last_iter = res.iter;
  if (factor.on) factor.solved(res.iter);
  total_iter += res.iter;
  last_residual = bnorm > 0.0 ? std::sqrt(res.rn2) / bnorm : 0.0;
}
