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
#include <string>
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

double StepControl::critical(const ViscousOperator &op, double *const *vel, const Limits &lim)
{
  const tagint *tag = atom->tag;
  const double A = lim.A, hfloor = set.hfloor;
  double best = INF, best_h = 0.0;
  int best_rule = GROWTH_OR_BOUND, best_i = -1, best_j = -1;
  for (const auto &l : op.links()) {
    const double hdot = SinterLaw::closing_rate(vel[l.i], vel[l.j], l.c.n);
    // a young contact (growing, below young R_p) is implicit: it does not limit the step (a
    // gap closing within the step is limited below, as a gap), but for the very first step
    // with gaps implicit, when those above hfloor R_p set its scale (first)
    if (!(l.c.h > 0.0)) continue;
    if (hdot > 0.0 && l.c.h < set.young * l.c.Rp && !(first && l.c.h >= hfloor * l.c.Rp)) continue;
    const double h = std::max(l.c.h, hfloor * l.c.Rp);
    if (hdot == 0.0) continue;
    const double dt = A * h / std::fabs(hdot);
    if (dt < best) {
      best = dt;
      best_rule = hdot > 0.0 ? GROWING : SHRINKING;
      best_h = l.c.h / l.c.Rp;
      best_i = l.i;
      best_j = l.j;
    }
  }
  for (const auto &g : op.gaps()) {
    if (gaps_free) break;
    const double closing = SinterLaw::closing_rate(vel[g.i], vel[g.j], g.n);
    if (closing <= 0.0) continue;
    // land: the step may carry the gap to contact and a small overlap, no further (pass:
    // to the overlap of pass_overlap); floor: the gap shrinks by at most A max(gap,
    // hfloor R_p) per step
    // (a gap closing within the step, gaps implicit: to at most the young overlap)
    const double dt = g.closes ? (g.gap + set.young * g.Rp) / closing
        : set.gaps_pass()      ? (g.gap + pass_overlap(g, closing)) / closing
        : lim.gaps_land        ? (g.gap + lim.land * g.Rp) / closing
                               : A * std::max(g.gap, hfloor * g.Rp) / closing;
    if (dt < best) {
      best = dt;
      best_rule = CLOSING_GAP;
      best_h = -g.gap / g.Rp;
      best_i = g.i;
      best_j = g.j;
    }
  }
  // the skin: a pair outside the neighbor list (and so outside the gaps above) must not
  // reach contact within the step.  With the positions of the list's build (neigh_modify
  // check yes) the rule is exact: no particle may be more than half the skin from where it
  // was at the build by the end of the step (the fix rebuilds the lists every step, so that
  // is the whole half skin); without them, at most skin_fraction of the skin per step
  int imax = -1;
  const double skin_dt = skin_room(vel, lim.skin_fraction, imax);
  if (imax >= 0) {
    const double dt = skin_dt;
    if (dt < best) {
      best = dt;
      best_rule = SKIN;
      best_h = 0.0;
      best_i = imax;
      best_j = -1;
    }
  }
  struct {
    double value;
    int rank;
  } mine = {best, comm->me}, winner;
  MPI_Allreduce(&mine, &winner, 1, MPI_DOUBLE_INT, MPI_MINLOC, world);
  double info[4] = {(double) best_rule, best_h, best_i >= 0 ? (double) tag[best_i] : 0.0,
                    best_j >= 0 ? (double) tag[best_j] : 0.0};
  MPI_Bcast(info, 4, MPI_DOUBLE, winner.rank, world);
  rule = (int) info[0];
  rule_h = info[1];
  rule_tags[0] = (tagint) info[2];
  rule_tags[1] = (tagint) info[3];
  return winner.value;
}

/* the largest step by the skin rule alone on this rank (imax: its atom, -1: none), and over
   all ranks (the adaptive step's fraction of the skin without the build's positions) */

double StepControl::skin_room(double *const *vel, double fraction, int &imax) const
{
  double **xhold = neighbor->dist_check ? neighbor->get_xhold() : nullptr;
  double **x = atom->x;
  double skin_dt = INF;
  imax = -1;
  for (int i = 0; i < atom->nlocal; i++) {
    const double v2 = vel[i][0] * vel[i][0] + vel[i][1] * vel[i][1] + vel[i][2] * vel[i][2];
    if (!(v2 > 0.0)) continue;
    double room = fraction * neighbor->skin;
    if (xhold) {
      const double d[3] = {x[i][0] - xhold[i][0], x[i][1] - xhold[i][1], x[i][2] - xhold[i][2]};
      room =
          std::max(0.5 * neighbor->skin - std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]), 0.0);
    }
    const double dt_i = room / std::sqrt(v2);
    if (dt_i < skin_dt) {
      skin_dt = dt_i;
      imax = i;
    }
  }
  return skin_dt;
}

double StepControl::skin_step(double *const *vel) const
{
  int imax;
  const double mine = skin_room(vel, ADAPTIVE_SKIN_FRACTION, imax);
  double all;
  MPI_Allreduce(&mine, &all, 1, MPI_DOUBLE, MPI_MIN, world);
  return all;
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
  return limit(
      critical(op, vel,
               Limits{set.max_change, landing_overlap(), ADAPTIVE_SKIN_FRACTION, set.gaps_land()}),
      &op, vel, old, limit_growth);
}

double StepControl::bound(double old, bool limit_growth)
{
  rule = GROWTH_OR_BOUND;
  rule_h = 0.0;
  // (a guess: the cut it sees does not count for resume)
  if (limit_growth) resume_step();
  const double pending = resume_pending;
  const double dt = limit(INF, nullptr, nullptr, old, limit_growth);
  resume_pending = pending;
  return dt;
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

double StepControl::limit(double dt, const ViscousOperator *op, double *const *vel, double old,
                          bool limit_growth)
{
  // no contact moves: keep (or grow) the step; the growth limit holds across runs too (a run
  // split into chunks takes the same steps): only the very first solve may start anywhere.
  // resume: a step that a closing gap or a landing time cut short is an event, not a change
  // of the dynamics; the next step may grow from the step before it (one-shot)
  if (limit_growth) resume_step();
  const double base = set.resume && limit_growth ? std::max(old, resume_base) : old;
  if (limit_growth && set.growth * base < dt) {
    dt = set.growth * base;
    rule = GROWTH_OR_BOUND;
  }
  const bool gap_cut = rule == CLOSING_GAP;
  if (!std::isfinite(dt)) dt = old;
  const double chosen = dt;
  dt = std::max(std::min(dt, set.dtmax), set.dtmin);
  // dtmin may force a step above the rule's: never past the hard limits
  if (dt > chosen && op) {
    const int saved_rule = rule;
    const double saved_h = rule_h, safe = hard_limit(*op, vel, set.order);
    if (dt > safe)
      error->all(FLERR,
                 "Fix sinter/overdamped: dtmin {:g} forces a step that cannot be accurate at "
                 "step {}: {}; lower dtmin below {:.3g} s",
                 set.dtmin, update->ntimestep, explain(dt, safe, set.order), safe);
    rule = saved_rule;
    rule_h = saved_h;
  }
  const double now = update->atime + (update->ntimestep - update->atimestep) * old;
  const double unlanded = dt;
  if (set.stoptime >= 0.0) land(dt, now, set.stoptime);
  if (set.landevery > 0.0)
    land(dt, now, (std::floor(now / set.landevery + 1.0e-9) + 1.0) * set.landevery);
  if (set.resume && limit_growth) resume_pending = gap_cut || dt < unlanded ? base : 0.0;
  if (!(dt > 0.0))
    error->all(FLERR, "Fix sinter/overdamped: adaptive time step is {} at step {}", dt,
               update->ntimestep);
  return dt;
}

/* ----------------------------------------------------------------------
   resume: the first call of a timestep takes the base the last step left
------------------------------------------------------------------------- */

void StepControl::resume_step()
{
  if (update->ntimestep == resume_at) return;
  resume_base = resume_pending;
  resume_pending = 0.0;
  resume_at = update->ntimestep;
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

/* ----------------------------------------------------------------------
   the fixed step against the hard limits: the stability limit of the
   integrator on the overlaps (AB2 at the step ratio 1: 1/2, Euler: 1), a
   closing gap landing with at most the overlap hfloor R_p, half the skin
------------------------------------------------------------------------- */

void StepControl::check_fixed(const ViscousOperator &op, double *const *vel, double dt, int order)
{
  const double safe = hard_limit(op, vel, order);
  if (dt > safe)
    error->all(FLERR,
               "Fix sinter/overdamped: the fixed timestep {:g} s cannot be accurate at step {}: "
               "{}; use the keyword 'adaptive' (e.g. adaptive 0.1) or a timestep below {:.3g} s",
               dt, update->ntimestep, explain(dt, safe, order), safe);
}

/* ---------------------------------------------------------------------- */

double StepControl::hard_limit(const ViscousOperator &op, double *const *vel, int order)
{
  return critical(op, vel, Limits{order == 2 ? 0.5 : 1.0, set.hfloor, 0.5, true});
}

/* ----------------------------------------------------------------------
   what the step dt above the hard limit safe would do (the rule that set it)
------------------------------------------------------------------------- */

std::string StepControl::explain(double dt, double safe, int order) const
{
  const double limit = order == 2 ? 0.5 : 1.0;
  if (rule == GROWING || rule == SHRINKING)
    return fmt::format(
        "the overlap of atoms {} and {} (h = {:.3g} R_p) would change by {:.3g} "
        "of max(h, hfloor R_p) in one step, above the stability limit {} of order {}",
        rule_tags[0], rule_tags[1], rule_h, limit * dt / safe, limit, order);
  if (rule == CLOSING_GAP)
    return fmt::format("the gap between atoms {} and {} (gap = {:.3g} R_p) would close into an "
                       "overlap above hfloor R_p = {:g} R_p in one step",
                       rule_tags[0], rule_tags[1], -rule_h, set.hfloor);
  return fmt::format("atom {} would move by {:.3g} neighbor skins in one step (more than half "
                     "a skin: pairs outside the neighbor list could meet unseen)",
                     rule_tags[0], 0.5 * dt / safe);
}
