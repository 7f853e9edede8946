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
   reduced the residual tenfold (or at tol).  The first solve of the step
   already has them at the c_n of the end-of-step overlap that the contact's
   own F_s would give a free pair, so that the passes start close by (from
   the explicit c_n at h0 they would start at a far too fast closing).  The step dt is the largest the
   step control may take (growth, dtmax, landing); the passes are repeated
   (twice at most) if the velocities then limit it to a shorter one.  The
   atoms of young contacts move by Euler (x += dt V, the overlap assumed).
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
}    // namespace

double FixSinterOverdamped::young_step_guess()
{
  const double old = update->dt;
  if (!adaptive || (insetup && dtprev == 0.0)) return old;
  return steps.bound(old, true);
}

void FixSinterOverdamped::prepare_young(double dt)
{
  youngs.clear();
  double **v = atom->v;
  double **f = atom->f;
  const int *type = atom->type;
  const double amin = pair->neck_min();
  const auto &links = op.links();
  for (int k = 0; k < (int) links.size(); k++) {
    const auto &l = links[k];
    if (!(l.c.h < steps.set.young * l.c.Rp)) continue;
    Young y;
    y.k = k;
    y.h0 = l.c.h;
    y.c0 = l.c.cn;
    y.kap = 4.0 * pair->coeffs(type[l.i], type[l.j]).kn * l.c.Rp * l.c.Rp;
    y.hm = 0.5 * amin * amin * l.c.Rp;
    y.cmin = y.kap * y.hm * y.hm;
    y.fs = l.c.Fs;
    const double *n = l.c.n;
    const double hdot0 = -((v[l.i][0] - v[l.j][0]) * n[0] + (v[l.i][1] - v[l.j][1]) * n[1] +
                           (v[l.i][2] - v[l.j][2]) * n[2]);
    const double hfree = YoungLaw::phi_inv(y.cmin, y.hm, y.kap,
                                           YoungLaw::phi(y.cmin, y.hm, y.kap, y.h0) + y.fs * dt);
    const double h1 = hfree;
    y.clin = YoungLaw::cn(y.cmin, y.hm, y.kap, h1);
    y.cj = y.clin;
    y.hdot = 0.0;
    y.applied = 0.0;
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
  const double old = update->dt;
  if (steps.set.young <= 0.0) {
    if (adaptive) {
      const double dt = steps.choose(op, vsolved, old, !insetup || dtprev > 0.0);
      if (dt != old) steps.set_dt(dt, this);
    }
    return;
  }
  double dt = guess;
  for (int round = 0; round < 3; round++) {
    implicit_young(dt, round > 0);
    if (!adaptive || last_young == 0) break;
    const double next = steps.choose(op, vsolved, old, !insetup || dtprev > 0.0);
    // the very first step may start from the critical step: passes again with it
    const bool first = insetup && dtprev == 0.0 && next > 1.01 * dt;
    if (!first && next >= 0.99 * dt) break;
    if (round == 2) {
      dt = std::min(dt, next);    // (the passes were for a slightly longer step: over-resisted)
      break;
    }
    dt = next;
  }
  if (adaptive && last_young == 0) dt = steps.choose(op, vsolved, old, !insetup || dtprev > 0.0);
  // the links as the pair has them again; the young atoms move by Euler
  for (const Young &y : youngs) {
    const auto &l = op.links()[y.k];
    op.set_normal_viscosity(y.k, y.c0);
    vprev[l.i][NPREV - 1] = 0.0;
    if (l.jlocal) vprev[l.j][NPREV - 1] = 0.0;
  }
  if (dt != update->dt) steps.set_dt(dt, this);
}

/* Newton passes for the young contacts at the step dt.  f, torque hold the residual of the
   linear model (the operator with c_n = clin on young contacts, linear in V) plus each young
   contact's correction (cbar - clin) hdot along n ("applied"). */

void FixSinterOverdamped::implicit_young(double dt, bool again)
{
  if (last_young == 0) return;
  double **f = atom->f;
  auto add_normal = [&](const Young &y, double amount) {
    const auto &l = op.links()[y.k];
    for (int d = 0; d < 3; d++) f[l.i][d] += amount * l.c.n[d];
    if (l.jlocal)
      for (int d = 0; d < 3; d++) f[l.j][d] -= amount * l.c.n[d];
  };
  auto hdot_of = [&](const Young &y) {
    const auto &l = op.links()[y.k];
    const double *vi = vsolved[l.i], *vj = vsolved[l.j];
    const double *n = l.c.n;
    return -((vi[0] - vj[0]) * n[0] + (vi[1] - vj[1]) * n[1] + (vi[2] - vj[2]) * n[2]);
  };
  auto corr_of = [&](const Young &y, double hdot) {
    return (YoungLaw::mean(y.cmin, y.hm, y.kap, y.h0, y.h0 + dt * hdot) - y.clin) * hdot;
  };
  for (Young &y : youngs) {
    if (again) add_normal(y, -y.applied);
    y.hdot = hdot_of(y);
    y.applied = corr_of(y, y.hdot);
    add_normal(y, y.applied);
  }
  const int maxnewton = 200;
  for (int it = 0;; it++) {
    const double rn = young_residual_norm();
    last_residual = last_bnorm > 0.0 ? rn / last_bnorm : 0.0;    // f_ID[2]: the nonlinear one
    if (rn <= tol * last_bnorm) break;
    if (it >= maxnewton)
      error->all(FLERR,
                 "Fix sinter/overdamped: the implicit passes of the young contacts did not "
                 "converge at step {} (relative residual {:.3g} > tol {:.3g} after {} passes): "
                 "lower young or the step (adaptive, dtmax)",
                 update->ntimestep, last_bnorm > 0.0 ? rn / last_bnorm : rn, tol, it);
    for (Young &y : youngs) {
      y.cj = YoungLaw::cn(y.cmin, y.hm, y.kap, y.h0 + dt * y.hdot);
      op.set_normal_viscosity(y.k, y.cj);
    }
    newton_pass = true;
    solve();
    newton_pass = false;
    last_newton++;
    total_newton++;
    // f = r - J dV: back to the linear model, plus the corrections at the new velocities
    for (Young &y : youngs) {
      const double hnew = hdot_of(y);
      const double corr = corr_of(y, hnew);
      add_normal(y, -(y.cj - y.clin) * (hnew - y.hdot) + corr - y.applied);
      y.applied = corr;
      y.hdot = hnew;
    }
  }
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
