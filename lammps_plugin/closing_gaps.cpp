/* ----------------------------------------------------------------------
   sinternet: fix sinter/overdamped, 'gaps implicit' (issue #11): a gap that
   closes within a step becomes a young contact from its closing time on,
   inside the step, instead of cutting the global step to land on it.
   Member functions of FixSinterOverdamped; the Newton passes are in
   young_contacts.cpp, the step control's side in step_control.cpp.  See
   doc/fix_sinter_overdamped.md (gaps implicit).

   This file is part of sinternet, distributed under the GNU General Public
   License version 2 or later (see LICENSE).
------------------------------------------------------------------------- */

#include "fix_sinter_overdamped.h"

#include "atom.h"
#include "pair_sinter_coble.h"

#include <cmath>

using namespace LAMMPS_NS;

namespace {
// the passes go on from the step's start when its residual is this many times below the one at
// the solved velocities (start_passes)
constexpr double START_RESIDUAL_RATIO = 100.0;
}    // namespace

/* ----------------------------------------------------------------------
   after the passes have converged: a gap of the neighbor list that the
   solved velocities close within the step, at tc = gap / closing rate (the
   rate of the step without the contact: the best estimate of the approach
   before it), becomes a young contact from tc on, inside the step.  It gets
   a link of the operator (link_gap), its sintering force acts for the share
   1 - tc / dt of the step (pull), and its mean c_n is that of the overlap
   [0, h1] over the step (YoungContact::mean: no resistance before contact).
   The clusters are relabelled with it (the momentum projection sees the two
   sides as one).  Returns whether any gap closes (the passes then go on: a
   closing gap moves its neighbours, and others may close too).
------------------------------------------------------------------------- */

bool FixSinterOverdamped::activate_gaps(double dt)
{
  link_closing_gaps(dt);
  int mine = 0;
  std::vector<size_t> pending;    // the new gaps: their corrections are applied in start_passes
  for (size_t q = 0; q < youngs.size(); q++) {
    Young &y = youngs[q];
    if (y.g < 0 || y.pull > 0.0) continue;
    if (!(y.hdot > 0.0) || !(-y.h0 < dt * y.hdot)) continue;
    y.tc = -y.h0 / y.hdot;
    y.pull = y.fs * (1.0 - y.tc / dt);
    y.set_free_overlap(dt);
    young_add_normal(y, -y.pull);
    op.set_normal_viscosity(y.k, y.slope(y.h0 + dt * y.hdot));
    op.set_gap_closes(y.g, true);
    pending.push_back(q);
    mine++;
  }
  int count = 0;
  MPI_Allreduce(&mine, &count, 1, MPI_INT, MPI_SUM, world);
  if (count == 0) return false;
  closing_gaps += count;
  gap_rounds++;
  relabel_now();
  start_passes(dt, pending);
  return true;
}

/* ----------------------------------------------------------------------
   back to inert gaps (a new round of passes at another step dt): the pulls
   leave f; the caller recomputes the corrections
------------------------------------------------------------------------- */

void FixSinterOverdamped::deactivate_gaps()
{
  if (closing_gaps == 0) return;
  for (Young &y : youngs) {
    if (y.g < 0 || !(y.pull > 0.0)) continue;
    young_add_normal(y, y.pull);
    y.pull = 0.0;
    y.tc = -1.0;
    op.set_normal_viscosity(y.k, 0.0);
    op.set_gap_closes(y.g, false);
  }
  closing_gaps = 0;
  relabel_now();
}

/* the clusters over the links as they are now, and again at the next step's first solve
   (whose links are the pair's contacts only); the unknowns too (a disc whose only link is a
   closing gap is one only while the gap closes: the residual norm of the passes counts it) */

void FixSinterOverdamped::relabel_now()
{
  relabel = true;
  label_clusters();
  relabel = true;
  assemble_preconditioner();
}

/* the gaps not linked yet that the solved velocities close within the step dt: links of the
   operator, inert (c_n = c_t = 0: only their activation makes them act), and young entries */

void FixSinterOverdamped::link_closing_gaps(double dt)
{
  const double *radius = atom->radius;
  const int *type = atom->type;
  const double amin = pair->neck_min();
  const int ngaps = (int) op.gaps().size();
  for (int g = 0; g < ngaps; g++) {
    const ViscousOperator::Gap gap = op.gaps()[g];
    if (gap.link >= 0) continue;
    const double *n = gap.n;
    const double closing = SinterLaw::closing_rate(vsolved[gap.i], vsolved[gap.j], n);
    if (!(closing > 0.0) || !(gap.gap < closing * dt)) continue;
    const double ri = radius[gap.i], rj = radius[gap.j];
    const double r = ri + rj + gap.gap;
    const double del[3] = {n[0] * r, n[1] * r, n[2] * r};
    SinterLaw::Contact c;
    SinterLaw::contact(pair->coeffs(type[gap.i], type[gap.j]), del, r, ri, rj, amin, c);
    c.cn = 0.0;
    c.ct = 0.0;    // (no neck, no tangential resistance within the closing step)
    Young y = young_entry(op.link_gap(g, c));
    y.c0 = 0.0;    // (the pair gave it no force)
    y.hdot = closing;
    youngs.push_back(y);
  }
}

/* the passes' state moved from the velocities V to the step's start V0, and the young
   contacts' corrections X_k to those at V0: f, torque become the residual kept at V0 before
   the step's first solve (the linear model with clin), less the pulls of the gaps active now.
   Restored, not recomputed: through the linear model, r(V) + C_lin (V - V0), the rounding grew
   with |C (V - V0)| (fast discs: a net force on a 30 000-disc cluster of 1e-5 of F_s, 32 000
   discs with precond factor).  Returns false (nothing moved) when the step has no start kept */

bool FixSinterOverdamped::move_to_step_start(double dt)
{
  if (step_start.size() != (size_t) 12 * atom->nlocal) return false;
  restore_state(step_start, true);
  share_velocities();
  for (const Young &y : youngs)
    if (y.g >= 0 && y.pull > 0.0) young_add_normal(y, -y.pull);
  for (Young &y : youngs) {
    y.hdot = young_hdot(y);
    y.applied = young_correction(y, dt, y.hdot);
    young_add_normal(y, y.applied);
  }
  return true;
}

/* ----------------------------------------------------------------------
   after a round of activations: where the passes go on from, the solved
   velocities V or the step's start V0 (the velocities its first solve
   started from), whichever has the far smaller residual.  A gap that a fast
   disc closes (a near-mechanism at the rim, resolved by precond factor) gets
   at V the mean c_n of the overlap its unresisted approach would reach,
   which grows as its square: at 32 000 discs the passes then started from
   1e9 of the sintering forces and stalled on the rounding of those forces.
   The balance is convex, so the passes converge from any start; from V0
   (not from rest) the parts of V along mechanisms, which no force sets, are
   those of the first solve, as the m -> 0 limit has them (from rest: 5.7 %
   RMS off at 8 000 discs, tol 1e-5).  The new gaps' corrections at V
   (pending) are measured on a copy of f and enter f only if the passes go
   on from V, so that their rounding never stays in it.
     r(V0) = r_0 - sum_k pull_k G_k + sum_k X_k(V0) G_k
   (r_0 the residual kept before the step's first solve, the linear model with clin on the
   young contacts; the active gaps' pulls; X_k the corrections; move_to_step_start).
------------------------------------------------------------------------- */

void FixSinterOverdamped::start_passes(double dt, const std::vector<size_t> &pending)
{
  keep_state(pass_start);    // (v, omega, f, torque at V without the pending corrections)
  auto from_v = [&]() {
    for (size_t q : pending) {
      Young &y = youngs[q];
      y.applied = young_correction(y, dt, y.hdot);
      young_add_normal(y, y.applied);
    }
  };
  for (size_t q : pending)
    young_add_normal(youngs[q], young_correction(youngs[q], dt, youngs[q].hdot));
  const double now = young_residual_norm();
  restore_state(pass_start, false);
  std::vector<double> kept;
  kept.reserve(2 * youngs.size());
  for (const Young &y : youngs) kept.insert(kept.end(), {y.hdot, y.applied});
  if (!move_to_step_start(dt)) return from_v();
  if (young_residual_norm() * START_RESIDUAL_RATIO < now) {
    v0_starts++;
    return;
  }
  // (from V: its residual, as it was, with the new gaps' corrections)
  restore_state(pass_start, true);
  share_velocities();
  for (size_t q = 0; q < youngs.size(); q++) {
    youngs[q].hdot = kept[2 * q];
    youngs[q].applied = kept[2 * q + 1];
  }
  from_v();
}
