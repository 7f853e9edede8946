/* ----------------------------------------------------------------------
   sinternet: fix sinter/overdamped, the young contacts (issue #11): new
   necks integrated implicitly per contact, so that the events of a large
   layer (a gap closing somewhere, a new neck's fast start) no longer set the
   global step.  Member functions of FixSinterOverdamped; the step control's
   side (young contacts do not limit the step, gaps pass) is in
   step_control.cpp.  See doc/fix_sinter_overdamped.md (young, gaps pass).

   This file is part of sinternet, distributed under the GNU General Public
   License version 2 or later (see LICENSE).
------------------------------------------------------------------------- */

#include "fix_sinter_overdamped.h"

#include "atom.h"
#include "error.h"
#include "pair_sinter_coble.h"
#include "update.h"

#include <algorithm>
#include <cmath>

using namespace LAMMPS_NS;

/* ----------------------------------------------------------------------
   young contacts (h < young R_p): the balance with c_n replaced by its mean
   over the step's overlap, cbar = (Phi(h0 + dt hdot) - Phi(h0)) / (dt hdot),
   Phi' = c_n: exact for a pair pulled by a constant force, for any step (a
   free pair's h^3 grows linearly).  cbar hdot grows monotonically with hdot,
   so the balance is the gradient of a convex function of the velocities and
   Newton converges: each pass is the CG solve with c_n(h0 + dt hdot) (the
   derivative of cbar hdot) on those contacts, inexact: its CG stops when it has
   reduced the residual tenfold (or at tol).  While a contact's end-of-step
   overlap still moves by more than a tenth from pass to pass, its slope is
   the chord of Phi to the overlap its own F_s gives a free pair instead
   (YoungContact::pass_slope): Phi ~ h^3 flattens towards a small overlap,
   and with the tangent a rim pair of 8 000 discs kept 0.65 of the residual
   per pass (doc/findings.md).  Any positive slope gives a descent direction
   of the convex function, so the line search below still makes the passes
   converge, and the tangent at the end converges fast.  The first solve of
   the step already has them at the c_n of the end-of-step overlap that the
   contact's own F_s would give a free pair, so that the passes start close
   by (from the explicit c_n at h0 they would start at a far too fast
   closing).  The step dt is the largest the step control may take (growth,
   dtmax, landing); the passes are repeated (twice at most) if the
   velocities then limit it to a shorter one.  The atoms of young contacts
   move by Euler (x += dt V, the overlap assumed).
------------------------------------------------------------------------- */

namespace {
struct YoungLaw {
  // c_n = kap max(h, hm)^2 (the regularised law: a >= amin R_p), Phi = int_0^h c_n
  static double cn(double cmin, double hm, double kap, double h)
  {
    return h <= hm ? cmin : kap * h * h;
  }
  static double phi(double cmin, double hm, double kap, double h)
  {
    return h <= hm ? cmin * h : cmin * hm + kap * (h * h * h - hm * hm * hm) / 3.0;
  }
  static double phi_inv(double cmin, double hm, double kap, double value)
  {
    return value <= cmin * hm ? value / cmin
                              : std::cbrt(hm * hm * hm + 3.0 * (value - cmin * hm) / kap);
  }
  static double mean(double cmin, double hm, double kap, double h0, double h1)
  {
    if (h0 <= hm && h1 <= hm) return cmin;
    if (h0 > hm && h1 > hm) return kap * (h0 * h0 + h0 * h1 + h1 * h1) / 3.0;
    if (std::fabs(h1 - h0) < 1.0e-9 * hm) return cn(cmin, hm, kap, 0.5 * (h0 + h1));
    return (phi(cmin, hm, kap, h1) - phi(cmin, hm, kap, h0)) / (h1 - h0);
  }
};
// the rounds of gap activation and passes per step (a gap that closes moves its neighbours)
constexpr int MAX_GAP_ROUNDS = 8;
// the least slope of an open closing gap in the passes' operator, as a share of c_min (a
// disc it is the only link of must stay an unknown; c_min itself slowed the passes' end)
constexpr double OPEN_SLOPE_SHARE = 1.0e-3;
// a pass takes the chord to the free pair's end (pass_slope) while the contact's end-of-step
// overlap moved by more than this share of itself in the last pass
constexpr double CHORD_MOVE = 0.1;
// the halvings of the step when the Newton passes of a try (keyword passes) do not converge
constexpr int MAX_PASS_HALVINGS = 3;
}    // namespace

/* a young contact: the law's mean and slope; a closing gap (g >= 0) resists only from
   contact on (Phi = 0 before it: no resistance along a hinge that closes it), at least
   c_min in the passes' operator (so that a disc it is the only link of stays an unknown), and
   not at all until it is found to close within the step (pull 0: inert) */

double YoungContact::mean(double h1) const
{
  if (g < 0) return YoungLaw::mean(cmin, hm, kap, h0, h1);
  if (!(pull > 0.0) || !(h1 > 0.0)) return 0.0;
  return YoungLaw::phi(cmin, hm, kap, h1) / (h1 - h0);
}

double YoungContact::slope(double h1) const
{
  if (g < 0) return YoungLaw::cn(cmin, hm, kap, h1);
  if (!(pull > 0.0)) return 0.0;
  if (h1 > 0.0) return YoungLaw::cn(cmin, hm, kap, h1);
  // open at these velocities: the secant to the free pair's end, (Phi(hfree) - 0) / (hfree -
  // h1), with which a pass lands a free pair on it (its true slope, 0, would send a disc that
  // only the gap stops far past it), never below a small share of c_min
  return std::max(YoungLaw::phi(cmin, hm, kap, hfree) / (hfree - h1), OPEN_SLOPE_SHARE * cmin);
}

double YoungContact::pass_slope(double h1) const
{
  const bool touching = g < 0 || (pull > 0.0 && h1 > 0.0);
  const bool moving = !(std::fabs(h1 - hlast) <= CHORD_MOVE * std::fabs(h1));
  if (!touching || !moving || !(std::fabs(h1 - hfree) > 1.0e-3 * hm)) return slope(h1);
  // (>= c_min: c_n >= c_min on both overlaps' range, a gap's h1 and hfree > 0)
  return (YoungLaw::phi(cmin, hm, kap, h1) - YoungLaw::phi(cmin, hm, kap, hfree)) / (h1 - hfree);
}

void YoungContact::set_free_overlap(double dt)
{
  const double start = g < 0 ? YoungLaw::phi(cmin, hm, kap, h0) : 0.0;
  hfree = YoungLaw::phi_inv(cmin, hm, kap, start + (g < 0 ? fs : pull) * dt);
  hlast = -HUGE_VAL;
}

/* the young contact of link k as the pair has it (a closing gap's link: inert, no force) */

FixSinterOverdamped::Young FixSinterOverdamped::young_entry(int k) const
{
  const auto &l = op.links()[k];
  const double amin = pair->neck_min();
  Young y;
  y.k = k;
  y.g = l.gap;
  y.h0 = l.c.h;
  y.c0 = l.c.cn;
  y.kap = 4.0 * pair->coeffs(atom->type[l.i], atom->type[l.j]).kn * l.c.Rp * l.c.Rp;
  y.hm = 0.5 * amin * amin * l.c.Rp;
  y.cmin = y.kap * y.hm * y.hm;
  y.fs = l.c.Fs;
  y.clin = y.cj = y.hdot = y.applied = y.pull = y.hfree = 0.0;
  y.tc = -1.0;
  y.hlast = -HUGE_VAL;
  return y;
}

double FixSinterOverdamped::young_step_guess()
{
  const double old = update->dt;
  if (!adaptive || (insetup && dtprev == 0.0)) return old;
  return steps.bound(old, true);
}

/* ---------------------------------------------------------------------- */

void FixSinterOverdamped::prepare_young(double dt)
{
  youngs.clear();
  double **v = atom->v;
  double **f = atom->f;
  const auto &links = op.links();
  for (int k = 0; k < (int) links.size(); k++) {
    const auto &l = links[k];
    if (!(l.c.h < steps.set.young * l.c.Rp)) continue;
    Young y = young_entry(k);
    const double *n = l.c.n;
    const double hdot0 = SinterLaw::closing_rate(v[l.i], v[l.j], n);
    y.set_free_overlap(dt);
    y.clin = YoungLaw::cn(y.cmin, y.hm, y.kap, y.hfree);
    y.cj = y.clin;
    // the solve's operator has clin here, so its right-hand side is f - (C* - C0) V0
    const double add = (y.clin - y.c0) * hdot0;
    for (int d = 0; d < 3; d++) f[l.i][d] += add * n[d];
    if (l.jlocal)
      for (int d = 0; d < 3; d++) f[l.j][d] -= add * n[d];
    op.set_normal_viscosity(k, y.clin);
    youngs.push_back(y);
  }
  int mine = (int) youngs.size(), count = 0;
  MPI_Allreduce(&mine, &count, 1, MPI_INT, MPI_SUM, world);
  last_young = count;
}

void FixSinterOverdamped::step_and_young(double guess)
{
  last_newton = 0;
  closing_gaps = 0;
  const double old = update->dt;
  if (steps.set.young <= 0.0) {
    if (adaptive) {
      const double dt = steps.choose(op, vsolved, old, !insetup || dtprev > 0.0);
      if (dt != old) steps.set_dt(dt, this);
    }
    return;
  }
  double dt = guess, uncut = 0.0;
  const bool implicit = last_young > 0 || steps.set.gaps_implicit();
  int halvings = 0;
  for (int round = 0; round < 3; round++) {
    // passes that do not converge (a plateau of the nonlinear residual) are tried again at
    // half the step, a few times, before the run stops
    if (!implicit_young(dt, round > 0 || halvings > 0)) {
      if (!adaptive || halvings == MAX_PASS_HALVINGS)
        error->all(FLERR,
                   "Fix sinter/overdamped: the implicit passes of the young contacts did not "
                   "converge at step {} (relative residual {:.3g} > tol {:.3g} after {} passes, "
                   "{}): lower young or the step (adaptive, dtmax), or allow more (passes){}",
                   update->ntimestep, last_residual, tol, maxpasses,
                   adaptive ? fmt::format("at steps down to {:.3g} s", dt) : "at the fixed step",
                   factor.on ? FactorPreconditioner::LARGE_LAYER_NOTE : "");
      halvings++;
      step_retries++;
      dt *= 0.5;
      round--;
      continue;
    }
    if (!adaptive || !implicit) break;
    // (the very first step with gaps implicit: a gap that closes within it lands, there are
    // no velocities yet to tell when; with resume the next step may return to the step the
    // contacts' rates would have taken, uncut: at the velocities of the last try, those of
    // the step taken; from the first guess's, 1 s, the second step was 4.5 times the first
    // and a 50-disc layer ended 19.8 % RMS off)
    if (steps.first) {
      steps.gaps_free = true;
      uncut = steps.choose(op, vsolved, old, false);
      steps.gaps_free = false;
    }
    const double next = steps.choose(op, vsolved, old, !insetup || dtprev > 0.0);
    // the very first step may start from the critical step: passes again with it
    const bool first = insetup && dtprev == 0.0 && next > 1.01 * dt;
    if (!first && next >= 0.99 * dt) break;
    if (round == 2) {
      dt = std::min(dt, next);    // (the passes were for a slightly longer step: over-resisted)
      break;
    }
    dt = next;
    step_retries++;
  }
  if (adaptive && !implicit) dt = steps.choose(op, vsolved, old, !insetup || dtprev > 0.0);
  // a fixed step: the parts the young contacts do not make implicit (shrinking overlaps, gaps
  // that do not close inside it, the skin) must be accurate at it, or the run stops
  if (!adaptive) steps.check_fixed(op, vsolved, dt, order);
  if (steps.set.resume && uncut > dt) steps.resume_pending = uncut / steps.set.growth;
  // the links as the pair has them again; the young atoms move by Euler
  for (const Young &y : youngs) {
    const auto &l = op.links()[y.k];
    op.set_normal_viscosity(y.k, y.c0);
    vprev[l.i][PREV_SET] = 0.0;
    if (l.jlocal) vprev[l.j][PREV_SET] = 0.0;
  }
  if (dt != update->dt) steps.set_dt(dt, this);
}

/* Newton passes for the young contacts at the step dt.  f, torque hold the residual of the
   linear model (the operator with c_n = clin on young contacts, linear in V) plus each young
   contact's correction (cbar - clin) hdot along n ("applied").  With gaps implicit the gaps
   that may close start inert; those that the converged velocities close within the step
   become young contacts from their closing time on, and the passes go on (closing_gaps.cpp). */

bool FixSinterOverdamped::implicit_young(double dt, bool again)
{
  if (last_young == 0 && !steps.set.gaps_implicit()) return true;
  // another try of the step (a shorter step, or half the step after passes that did not
  // converge) after one whose gaps closed: from the step's start V0.  From the last try's
  // velocities the parts along mechanisms would stay those that its active gaps set (inert
  // again, nothing resists them): a dangling disc rolled on (50 discs, seed 58, halvings: 15 %
  // RMS off).  Without active gaps those parts are V0's anyway (CG keeps them), and the passes
  // go on from the last try's velocities
  const bool after_gaps = again && closing_gaps > 0;
  if (again) deactivate_gaps();
  if (after_gaps) move_to_step_start(dt);
  for (Young &y : youngs) {
    if (again) young_add_normal(y, -y.applied);
    if (y.g < 0) y.set_free_overlap(dt);
    y.hdot = young_hdot(y);
    y.applied = young_correction(y, dt, y.hdot);
    young_add_normal(y, y.applied);
  }
  if (!newton_passes(dt)) return false;
  // (a closing gap moves its neighbours: others may close then too)
  // (a round stops when a disc would leave the skin within dt: the gaps of the neighbor list
  // no longer hold all it may close, and the step control takes a shorter step)
  // (not in the very first step: there are no velocities yet to tell when a gap closes, and
  // from a first guess far too long the active gaps set the mechanisms' velocities; its
  // closing gaps land, as with gaps land)
  if (steps.set.gaps_implicit() && !(insetup && dtprev == 0.0))
    for (int round = 0; round < MAX_GAP_ROUNDS; round++) {
      if (adaptive && steps.skin_step(vsolved) < dt) break;
      if (!activate_gaps(dt)) break;
      if (!newton_passes(dt)) return false;
    }
  return true;
}

void FixSinterOverdamped::young_add_normal(const Young &y, double amount)
{
  double **f = atom->f;
  const auto &l = op.links()[y.k];
  for (int d = 0; d < 3; d++) f[l.i][d] += amount * l.c.n[d];
  if (l.jlocal)
    for (int d = 0; d < 3; d++) f[l.j][d] -= amount * l.c.n[d];
}

double FixSinterOverdamped::young_hdot(const Young &y) const
{
  const auto &l = op.links()[y.k];
  return SinterLaw::closing_rate(vsolved[l.i], vsolved[l.j], l.c.n);
}

double FixSinterOverdamped::young_correction(const Young &y, double dt, double hdot) const
{
  return (y.mean(y.h0 + dt * hdot) - y.clin) * hdot;
}

bool FixSinterOverdamped::newton_passes(double dt)
{
  for (int it = 0;; it++) {
    const double rn = young_residual_norm();
    last_residual = last_bnorm > 0.0 ? rn / last_bnorm : 0.0;    // f_ID[2]: the nonlinear one
    if (rn <= tol * last_bnorm) return true;
    if (it >= maxpasses) return false;
    for (Young &y : youngs) {
      const double h1 = y.h0 + dt * y.hdot;
      y.cj = y.pass_slope(h1);
      y.hlast = h1;
      op.set_normal_viscosity(y.k, y.cj);
    }
    keep_state(pass_start);
    newton_pass = true;
    solve();
    newton_pass = false;
    last_newton++;
    total_newton++;
    newton_step_length(dt);
    // f = r - J dV: back to the linear model, plus the corrections at the new velocities
    for (Young &y : youngs) {
      const double hnew = young_hdot(y);
      const double corr = young_correction(y, dt, hnew);
      young_add_normal(y, -(y.cj - y.clin) * (hnew - y.hdot) + corr - y.applied);
      y.applied = corr;
      y.hdot = hnew;
    }
  }
}

/* ----------------------------------------------------------------------
   the line search of a Newton pass.  The balance is the gradient of a convex
   function Psi of the velocities (the young contacts' c_n grows with h), so
   along the pass's direction d = V - V_start its slope
     phi'(a) = -F(a).d,  F(a) = (1 - a) R0 + a F1 + sum_k X_k(a) G_k
   grows monotonically (R0, F1: the residual before and after the linear solve,
   X_k: the young contact's change against the linear model, G_k its normal
   on i and j).  A full step that passes the minimum (c_n ~ h^2 makes Newton
   overshoot from below, far: a closing gap, a hinge) is cut back to where the
   slope is again small and negative, so that Psi decreases at every pass and
   the passes converge from any start.  Only sums over the young contacts and
   one global sum per trial: no product with C.
------------------------------------------------------------------------- */

double FixSinterOverdamped::newton_step_length(double dt)
{
  const int nlocal = atom->nlocal;
  double **v = atom->v, **omega = atom->omega, **f = atom->f, **torque = atom->torque;
  // s0 = R0.d, s1 = F1.d over the owned atoms (velocities against forces, omega against torques)
  double loc[2] = {0.0, 0.0}, glob[2];
  for (int i = 0; i < nlocal; i++) {
    const double *s = &pass_start[(size_t) 12 * i];
    for (int d = 0; d < 3; d++) {
      const double dv = v[i][d] - s[d], dw = omega[i][d] - s[3 + d];
      loc[0] += s[6 + d] * dv + s[9 + d] * dw;
      loc[1] += f[i][d] * dv + torque[i][d] * dw;
    }
  }
  MPI_Allreduce(loc, glob, 2, MPI_DOUBLE, MPI_SUM, world);
  const double g0 = -glob[0];
  // per young contact: the change delta of hdot along d, and the owned share w of G_k.d
  std::vector<double> delta(youngs.size()), share(youngs.size());
  for (size_t q = 0; q < youngs.size(); q++) {
    const Young &y = youngs[q];
    const auto &l = op.links()[y.k];
    const double *vi = vsolved[l.i], *vj = vsolved[l.j], *n = l.c.n;
    delta[q] = young_hdot(y) - y.hdot;
    const double *si = &pass_start[(size_t) 12 * l.i];
    double w = 0.0;
    for (int d = 0; d < 3; d++) w += n[d] * (vi[d] - si[d]);
    if (l.jlocal) {
      const double *sj = &pass_start[(size_t) 12 * l.j];
      for (int d = 0; d < 3; d++) w -= n[d] * (vj[d] - sj[d]);
    }
    share[q] = w;
  }
  auto slope = [&](double a) {
    double sum = 0.0, global = 0.0;
    for (size_t q = 0; q < youngs.size(); q++) {
      const Young &y = youngs[q];
      const double hd = y.hdot + a * delta[q];
      const double corr = young_correction(y, dt, hd);
      sum += (-a * (y.cj - y.clin) * delta[q] + corr - y.applied) * share[q];
    }
    MPI_Allreduce(&sum, &global, 1, MPI_DOUBLE, MPI_SUM, world);
    return -(1.0 - a) * glob[0] - a * glob[1] - global;
  };
  // (not a descent direction: round-off at convergence, keep the pass)
  if (!(g0 < 0.0)) return 1.0;
  double hi = 1.0, ghi = slope(1.0);
  if (ghi <= 1.0e-2 * std::fabs(g0)) return 1.0;
  // regula falsi on the monotone slope, kept off the ends of the bracket, to a point where
  // the slope is small and negative; if none is found, the last point where Psi still
  // decreases (lo), or half the bracket if that is the start
  double lo = 0.0, glo = g0, a = 0.0;
  for (int it = 0; it < 60 && a == 0.0; it++) {
    const double trial = lo + (hi - lo) * std::min(0.99, std::max(0.01, glo / (glo - ghi)));
    const double g = slope(trial);
    if (g <= 0.0 && g >= 0.5 * g0)
      a = trial;
    else if (g < 0.0) {
      lo = trial;
      glo = g;
    } else {
      hi = trial;
      ghi = g;
    }
  }
  if (a == 0.0) a = lo > 0.0 ? lo : 0.5 * hi;
  // V = V_start + a d, F = (1 - a) R0 + a F1 (the young contacts' terms follow in the caller)
  for (int i = 0; i < nlocal; i++) {
    const double *s = &pass_start[(size_t) 12 * i];
    for (int d = 0; d < 3; d++) {
      v[i][d] = s[d] + a * (v[i][d] - s[d]);
      omega[i][d] = s[3 + d] + a * (omega[i][d] - s[3 + d]);
      f[i][d] = (1.0 - a) * s[6 + d] + a * f[i][d];
      torque[i][d] = (1.0 - a) * s[9 + d] + a * torque[i][d];
    }
  }
  share_velocities();
  return a;
}

/* the weighted norm of the residual f, torque / R_i over the live components (as the solve) */

double FixSinterOverdamped::young_residual_norm()
{
  const int nlocal = atom->nlocal;
  const int *mask = atom->mask;
  double **f = atom->f;
  double **torque = atom->torque;
  const double *radius = atom->radius;
  double sum = 0.0;
  for (int i = 0; i < nlocal; i++) {
    if (!(mask[i] & groupbit)) continue;
    for (int k = 0; k < ndof; k++) {
      const int d = unknowns.dofs[k];
      if (dinv[i][d] == 0.0) continue;
      const double r = d < 3 ? f[i][d] : torque[i][d - 3] / radius[i];
      sum += r * r;
    }
  }
  double global = 0.0;
  MPI_Allreduce(&sum, &global, 1, MPI_DOUBLE, MPI_SUM, world);
  return std::sqrt(global);
}
