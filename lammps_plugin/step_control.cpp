/* ----------------------------------------------------------------------
   sinternet: the adaptive time step of fix sinter/overdamped (see
   step_control.h and doc/fix_sinter_overdamped.md).

   This file is part of sinternet, distributed under the GNU General Public
   License version 2 or later (see LICENSE).
------------------------------------------------------------------------- */

#include "step_control.h"

#include "atom.h"
#include "comm.h"
#include "error.h"
#include "fix.h"
#include "force.h"
#include "modify.h"
#include "neighbor.h"
#include "output.h"
#include "pair.h"
#include "pair_sinter_coble.h"
#include "update.h"

#include <algorithm>
#include <cmath>
#include <limits>

using namespace LAMMPS_NS;

namespace {
constexpr double INF = std::numeric_limits<double>::infinity();
}    // namespace

/* ----------------------------------------------------------------------
   the one stability rule of the step control: on the Coble growth
   (linearised: a perturbation of h decays at the rate 2 hdot / h) a
   relative change A per step puts the step at z = -2 A on the real axis.
   Variable-step AB2 with the step ratio r is stable there for
   z > -2 / (1 + r), i.e. A < 1 / (1 + r), and r <= growth; explicit Euler
   for z > -2, A < 1
------------------------------------------------------------------------- */

void StepControl::check(int order) const
{
  if (set.dtmin > set.dtmax)
    error->all(FLERR, "Fix sinter/overdamped: dtmin {} is larger than dtmax {}", set.dtmin,
               set.dtmax);
  const double limit = order == 2 ? 1.0 / (1.0 + set.growth) : 1.0;
  if (set.max_change > 0.0 && !(set.max_change < limit))
    error->all(FLERR,
               "Fix sinter/overdamped: adaptive {} with growth {} is unstable: with order 2 "
               "(AB2) adaptive must be < 1/(1 + growth) = {:.4g} (with order 1: < 1); lower "
               "adaptive or growth",
               set.max_change, set.growth, limit);
}

/* ----------------------------------------------------------------------
   the critical step over the contacts, the gaps and the skin (the limiting
   pair's rule and h / R_p: MPI_MINLOC over the ranks)
------------------------------------------------------------------------- */

double StepControl::critical(const ViscousOperator &op, double *const *vel)
{
  const int nlocal = atom->nlocal;
  const double A = set.max_change, hfloor = set.hfloor;
  double best = INF, best_h = 0.0;
  int best_rule = GROWTH_OR_BOUND;
  for (const auto &l : op.links()) {
    const double *vi = vel[l.i], *vj = vel[l.j];
    const double *n = l.c.n;
    const double hdot = -((vi[0] - vj[0]) * n[0] + (vi[1] - vj[1]) * n[1] + (vi[2] - vj[2]) * n[2]);
    // a young contact (growing, below young R_p) is implicit: it does not limit the step
    if (hdot > 0.0 && l.c.h < set.young * l.c.Rp) continue;
    const double h = std::max(l.c.h, hfloor * l.c.Rp);
    if (hdot == 0.0) continue;
    const double dt = A * h / std::fabs(hdot);
    if (dt < best) {
      best = dt;
      best_rule = hdot > 0.0 ? GROWING : SHRINKING;
      best_h = l.c.h / l.c.Rp;
    }
  }
  for (const auto &g : op.gaps()) {
    const double *vi = vel[g.i], *vj = vel[g.j];
    const double closing =
        -((vi[0] - vj[0]) * g.n[0] + (vi[1] - vj[1]) * g.n[1] + (vi[2] - vj[2]) * g.n[2]);
    if (closing <= 0.0) continue;
    // land: the step may carry the gap to contact and a small overlap, no further (pass:
    // to the overlap of pass_overlap); floor: the gap shrinks by at most A max(gap,
    // hfloor R_p) per step
    const double dt = set.gaps_pass ? (g.gap + pass_overlap(g, closing)) / closing
        : set.gaps_land             ? (g.gap + landing_overlap() * g.Rp) / closing
                                    : A * std::max(g.gap, hfloor * g.Rp) / closing;
    if (dt < best) {
      best = dt;
      best_rule = CLOSING_GAP;
      best_h = -g.gap / g.Rp;
    }
  }
  // no particle moves more than a quarter of the skin per step: a pair outside the list
  // (and so outside the gaps above) cannot reach contact within one step
  double vmax2 = 0.0;
  for (int i = 0; i < nlocal; i++)
    vmax2 = std::max(vmax2, vel[i][0] * vel[i][0] + vel[i][1] * vel[i][1] + vel[i][2] * vel[i][2]);
  if (vmax2 > 0.0) {
    const double dt = 0.25 * neighbor->skin / std::sqrt(vmax2);
    if (dt < best) {
      best = dt;
      best_rule = SKIN;
      best_h = 0.0;
    }
  }
  struct {
    double value;
    int rank;
  } mine = {best, comm->me}, winner;
  MPI_Allreduce(&mine, &winner, 1, MPI_DOUBLE_INT, MPI_MINLOC, world);
  double info[2] = {(double) best_rule, best_h};
  MPI_Bcast(info, 2, MPI_DOUBLE, winner.rank, world);
  rule = (int) info[0];
  rule_h = info[1];
  return winner.value;
}

/* ----------------------------------------------------------------------
   the step that would pass target ends on it (a few ulp past it, so that
   'time >= T' holds there and dumps by time fire), and one that would stop
   within a step of it becomes half of the rest (no sliver steps)
------------------------------------------------------------------------- */

void StepControl::land(double &dt, double now, double target) const
{
  const double left = target - now;
  if (!(left > 0.0)) return;
  if (dt >= left)
    dt = left + 8.0 * std::numeric_limits<double>::epsilon() * std::fabs(target);
  else if (dt > 0.5 * left)
    dt = 0.5 * left;
}

/* ---------------------------------------------------------------------- */

double StepControl::choose(const ViscousOperator &op, double *const *vel, double old,
                           bool limit_growth)
{
  return limit(critical(op, vel), old, limit_growth);
}

double StepControl::bound(double old, bool limit_growth)
{
  rule = GROWTH_OR_BOUND;
  rule_h = 0.0;
  return limit(INF, old, limit_growth);
}

/* ----------------------------------------------------------------------
   gaps pass: the overlap h* a closing gap may pass to within a step.  From
   the instant of contact a free new neck pulled by F_s follows Phi(h) =
   F_s t (Phi' = c_n = kap h^2, kap = 4 kn R_p^2); the pair moving on at the
   closing speed v stays behind it while v t <= h(t), i.e. up to the overlap
   where the mean c_n over [0, h*], kap h*^2 / 3, is F_s / v.  At most young
   R_p (a young contact at the next step); a fast approach whose h* is inside
   the amin plateau lands as with gaps land
------------------------------------------------------------------------- */

double StepControl::pass_overlap(const ViscousOperator::Gap &g, double closing) const
{
  const int *type = atom->type;
  const SinterLaw::Coeffs &k = pair->coeffs(type[g.i], type[g.j]);
  const double amin = pair->neck_min();
  const double kap = 4.0 * k.kn * g.Rp * g.Rp;
  const double hstar = std::min(std::sqrt(3.0 * k.ks * g.Rp / (closing * kap)), set.young * g.Rp);
  const double land = landing_overlap() * g.Rp;
  return hstar > 0.5 * amin * amin * g.Rp ? std::max(hstar, land) : land;
}

double StepControl::limit(double dt, double old, bool limit_growth)
{
  // no contact moves: keep (or grow) the step; the growth limit holds across runs too (a run
  // split into chunks takes the same steps): only the very first solve may start anywhere
  if (limit_growth && set.growth * old < dt) {
    dt = set.growth * old;
    rule = GROWTH_OR_BOUND;
  }
  if (!std::isfinite(dt)) dt = old;
  dt = std::max(std::min(dt, set.dtmax), set.dtmin);
  const double now = update->atime + (update->ntimestep - update->atimestep) * old;
  if (set.stoptime >= 0.0) land(dt, now, set.stoptime);
  if (set.landevery > 0.0)
    land(dt, now, (std::floor(now / set.landevery + 1.0e-9) + 1.0) * set.landevery);
  if (!(dt > 0.0))
    error->all(FLERR, "Fix sinter/overdamped: adaptive time step is {} at step {}", dt,
               update->ntimestep);
  return dt;
}

/* ---------------------------------------------------------------------- */

void StepControl::set_dt(double dt, Fix *self)
{
  update->update_time();
  update->dt = dt;
  update->dt_default = 0;
  if (force->pair) force->pair->reset_dt();
  for (auto &ifix : modify->get_fix_list())
    if (ifix != self) ifix->reset_dt();
  output->reset_dt();
}
