/* ----------------------------------------------------------------------
   sinternet: the checks around the solve of fix sinter/overdamped (see
   solve_checks.h and doc/fix_sinter_overdamped.md).

   This file is part of sinternet, distributed under the GNU General Public
   License version 2 or later (see LICENSE).
------------------------------------------------------------------------- */

#include "solve_checks.h"

#include "atom.h"
#include "comm.h"
#include "error.h"
#include "update.h"

#include <algorithm>
#include <cmath>

using namespace LAMMPS_NS;

namespace {
// coefficients spanning more than this factor make CG with a diagonal preconditioner need
// more than ~1e4 iterations (about sqrt of the condition number)
constexpr double ILL_CONDITIONED = 1.0e8;
// a free cluster's net force below this share of the RMS sintering force may be rounding
// (measured: 1.6e-9 to 1.4e-7 on 8000 discs at tol 1e-9 and 1e-8, 1.5e-7 on 32 000 discs at
// tol 1e-8): it is removed, with a warning.  An external force this small on a free cluster
// has no balance without inertia either
constexpr double ROUNDING_SHARE = 1.0e-6;
// a CG residual that stalls below this share of the sintering forces may be such rounding
// (the net forces measured on 8000 discs were below 1.4e-7 of the sintering forces)
constexpr double ROUNDING_FLOOR = 1.0e-4;
}    // namespace

/* ---------------------------------------------------------------------- */

void SolveChecks::consistent(const Unknowns &unknowns, double *const *minv, int groupbit,
                             FreeClusters &clusters, double scale, double rms_force, double inertia,
                             const char *note)
{
  const Unknowns::Frozen frozen = unknowns.largest_frozen_force(minv, groupbit);
  struct {
    double value;
    int rank;
  } mine = {frozen.force, comm->me}, worst;
  MPI_Allreduce(&mine, &worst, 1, MPI_DOUBLE_INT, MPI_MAXLOC, world);
  if (worst.value > scale) {
    double tag = (double) frozen.tag;
    MPI_Bcast(&tag, 1, MPI_DOUBLE, worst.rank, world);
    // a disc that a closing gap joined to a free cluster for part of a step keeps its share of
    // the rounding removed from that cluster when the gap is let go again: a free cluster of
    // one, its force below ROUNDING_SHARE is rounding too (it is not an unknown: nothing reads
    // it), and is not an error
    const double own = worst.value / std::max(rms_force, 1.0e-300);
    if (own < ROUNDING_SHARE) {
      if (!frozen_rounding_seen && comm->me == 0)
        error->warning(FLERR,
                       "Fix sinter/overdamped: atom {} has no contact and a force of {:.2g} RMS "
                       "sintering forces at step {}, below what rounding leaves (a share of the "
                       "net force removed from a free cluster it was joined to); it is ignored "
                       "(reported once; f_ID[13] is the largest such share)",
                       (tagint) tag, own, update->ntimestep);
      frozen_rounding_seen = true;
      rounding_removed = std::max(rounding_removed, own);
    } else
      error->all(
          FLERR,
          "Fix sinter/overdamped: atom {} has a force (or torque / R) of {:.3g} N at step {} "
          "along a motion that no contact resists (it has no contact, or eta 0 leaves its "
          "spin free): without inertia no velocity balances it; remove the external force "
          "or take the atom out of the fix group",
          (tagint) tag, worst.value, update->ntimestep);
  }
  const FreeClusters::Resultant res = clusters.largest_resultant(atom->f);
  if (!(res.force > scale)) return;
  const double share = res.force / std::max(rms_force, 1.0e-300);
  if (share < ROUNDING_SHARE) {
    if (rounding_removed == 0.0 && comm->me == 0)
      error->warning(FLERR,
                     "Fix sinter/overdamped: removed a net force of {:.2g} RMS sintering forces "
                     "(and the net torque) from the free cluster of {} atoms containing atom {} "
                     "at step {}: rounding of viscous terms far larger than the sintering forces "
                     "leaves it, and tol {:g} is below it (reported once; f_ID[13] is the largest "
                     "removed; an external force on a free cluster needs an anchor: atoms "
                     "outside the group)",
                     share, res.size, (tagint) res.label, update->ntimestep,
                     scale / std::max(rms_force, 1.0e-300));
    rounding_removed = std::max(rounding_removed, share);
    clusters.remove_resultants(inertia, minv);
    return;
  }
  error->all(FLERR,
             "Fix sinter/overdamped: a net force of {:.3g} N acts on the free cluster of {} atoms "
             "containing atom {} at step {}: the sintering forces are internal, so it is "
             "external, and without inertia no velocity balances it; remove it, or anchor the "
             "cluster (atoms outside the fix group are walls){}",
             res.force, res.size, (tagint) res.label, update->ntimestep, note);
}

/* ---------------------------------------------------------------------- */

std::string SolveChecks::conditioning(const ViscousOperator &op, double neck, bool always)
{
  const ViscousOperator::Spread s = op.spread();
  double ext[2] = {s.cmin, -s.cmax}, glob[2];
  MPI_Allreduce(ext, glob, 2, MPI_DOUBLE, MPI_MIN, world);
  const double span = glob[0] > 0.0 ? -glob[1] / glob[0] : INFINITY;
  struct {
    double value;
    int rank;
  } mine = {s.smallest >= 0 ? op.links()[s.smallest].c.a / op.links()[s.smallest].c.Rp : INFINITY,
            comm->me},
    best;
  MPI_Allreduce(&mine, &best, 1, MPI_DOUBLE_INT, MPI_MINLOC, world);
  double info[3] = {0.0, 0.0, 0.0};
  if (s.smallest >= 0) {
    const ViscousOperator::Link &l = op.links()[s.smallest];
    info[0] = (double) atom->tag[l.i];
    info[1] = (double) atom->tag[l.j];
    info[2] = l.c.h / l.c.Rp;
  }
  MPI_Bcast(info, 3, MPI_DOUBLE, best.rank, world);
  if (!always && !(span > ILL_CONDITIONED)) return "";
  return fmt::format("the normal viscous coefficients of the contacts span a factor {:.3g} "
                     "(smallest neck a = {:.3g} R_p, h = {:.3g} R_p, atoms {} and {}; viscous "
                     "terms use a >= {:g} R_p){}",
                     span, best.value, info[2], (tagint) info[0], (tagint) info[1], neck,
                     span > ILL_CONDITIONED
                         ? ": the system is ill-conditioned; raise the fix keyword amin, the "
                           "minimum neck radius of the viscous terms"
                         : "");
}

/* ---------------------------------------------------------------------- */

void SolveChecks::failure(const SinterCG::Result &res, double bnorm, double tol, int maxiter,
                          const ViscousOperator &op, double neck, bool factor_limit)
{
  const bigint step = update->ntimestep;
  if (res.status == SinterCG::Status::NOT_FINITE) {
    const std::string cond = conditioning(op, neck, true);
    error->all(FLERR, "Fix sinter/overdamped: NaN or infinity in the solve at step {}: {}", step,
               cond);
  } else if (res.status == SinterCG::Status::BREAKDOWN) {
    error->all(FLERR,
               "Fix sinter/overdamped: CG breakdown at step {}: a search direction that no "
               "contact resists (p.Cp = {:.3g}) carries part of the forces, so they are not in "
               "the range of the viscous matrix: an external force along a mechanism (a disc "
               "rolling on its only neck, a hinge)? Remove the force or anchor the particles",
               step, res.value);
  } else if (res.status == SinterCG::Status::STALLED) {
    const double rel = bnorm > 0.0 ? std::sqrt(res.rn2) / bnorm : std::sqrt(res.rn2);
    if (rel < ROUNDING_FLOOR)
      error->all(FLERR,
                 "Fix sinter/overdamped: CG stalled at step {}: the true residual stays at {:.3g} "
                 "of the sintering forces, above tol {:g}, after {} iterations: the forces are "
                 "consistent only to that level (on a large layer: the rounding of viscous terms "
                 "far larger than the sintering forces, cancelling; else a small external force "
                 "along a mechanism); raise tol above {:.2g}",
                 step, rel, tol, res.iter, 2.0 * rel);
    error->all(FLERR,
               "Fix sinter/overdamped: CG stalled at step {}: the residual is still {:.3g} of "
               "the sintering forces after {} iterations, so part of the forces is not in the "
               "range of the viscous matrix: an external force along a mechanism (a disc "
               "rolling on its only neck, a hinge)? Remove the force or anchor the particles",
               step, rel, res.iter);
  } else if (res.status == SinterCG::Status::MAXITER) {
    const double rel = bnorm > 0.0 ? std::sqrt(res.rn2) / bnorm : std::sqrt(res.rn2);
    std::string cause = conditioning(op, neck, false);
    if (cause.empty())
      cause = factor_limit
          ? fmt::format("the iteration limit: precond factor stops a solve at {} iterations; "
                        "raise tol (now {:g}) or use precond globalmass",
                        maxiter, tol)
          : fmt::format("the iteration limit: raise maxiter (now {}) or tol (now {:g})", maxiter,
                        tol);
    error->all(FLERR,
               "Fix sinter/overdamped: CG did not converge at step {}: relative residual {:.3g} "
               "> tol {:.3g} after {} iterations; cause: {}",
               step, rel, tol, res.iter, cause);
  } else if (res.status == SinterCG::Status::DIVERGED) {
    error->all(FLERR,
               "Fix sinter/overdamped: CG diverged at step {}: its residual grew {:g}-fold over "
               "the least it reached ({:.3g} of the sintering forces), the rounding of its "
               "preconditioner; use precond globalmass",
               step, SinterCG::DIVERGENCE, bnorm > 0.0 ? res.value / bnorm : res.value);
  }
}

/* ---------------------------------------------------------------------- */

const char *SolveChecks::failed_as(const SinterCG::Result &res)
{
  return res.status == SinterCG::Status::DIVERGED  ? "diverged"
      : res.status == SinterCG::Status::BREAKDOWN  ? "broke down"
      : res.status == SinterCG::Status::NOT_FINITE ? "met a NaN"
                                                   : "did not converge";
}

void SolveChecks::factor_failure(const SinterCG::Result &res, double bnorm, double tol,
                                 double shift, double best)
{
  const double rel = bnorm > 0.0 ? best / bnorm : best;
  const char *what = failed_as(res);
  error->all(FLERR,
             "Fix sinter/overdamped: CG with precond factor {} at step {} at every shift up to "
             "{:g} (the least relative residual of the attempts {:.3g} > tol {:g}): the rounding "
             "of velocities along the layer's near-mechanisms, which the factor amplifies by 1 "
             "/ shift, is above tol; use precond globalmass, or raise tol above {:.2g}",
             what, update->ntimestep, shift, rel, tol, 2.0 * rel);
}

/* ----------------------------------------------------------------------
   atoms that swing back and forth (Swing): the first step with one is reported
------------------------------------------------------------------------- */

void SolveChecks::Swing::add(double *state, const double *d, const double *v, const double *vprev,
                             double radius, tagint tag)
{
  const double move = std::sqrt(d[0] * d[0] + d[1] * d[1]) / radius;
  const bool flip = v[0] * vprev[0] + v[1] * vprev[1] < 0.0;
  state[0] = DECAY * state[0] + (flip ? 1.0 : 0.0);
  state[1] = DECAY * state[1] + move;
  if (!(state[0] >= SWING_FLIPS) || !(state[1] > SWING_PATH)) return;
  count++;
  if (state[1] > worst) {
    worst = state[1];
    worst_tag = tag;
  }
}

void SolveChecks::swinging(const Swing &mine)
{
  if (swing_seen) return;
  int count = 0;
  MPI_Allreduce(&mine.count, &count, 1, MPI_INT, MPI_SUM, world);
  if (count == 0) return;
  swing_seen = true;
  struct {
    double value;
    int rank;
  } me = {mine.worst, comm->me}, top;
  MPI_Allreduce(&me, &top, 1, MPI_DOUBLE_INT, MPI_MAXLOC, world);
  tagint tag = mine.worst_tag;
  MPI_Bcast(&tag, 1, MPI_LMP_TAGINT, top.rank, world);
  if (comm->me == 0)
    error->warning(FLERR,
                   "Fix sinter/overdamped: {} atom(s) went back and forth at step {}, their "
                   "velocity reversing step after step (atom {}: a path of {:.3g} radii over its "
                   "last steps): the step does not resolve their motion, as for a bent bridge "
                   "of necks held at both ends, which straightens at a speed that diverges as "
                   "it does (doc/findings.md, \"a bent bridge straightens\"); their positions "
                   "are uncertain by about that path, and no setting of the step resolves it "
                   "yet (reported once)",
                   count, update->ntimestep, tag, top.value);
}
