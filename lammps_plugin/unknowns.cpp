/* ----------------------------------------------------------------------
   sinternet: the unknowns of the solve of fix sinter/overdamped (see
   unknowns.h and doc/fix_sinter_overdamped.md).

   This file is part of sinternet, distributed under the GNU General Public
   License version 2 or later (see LICENSE).
------------------------------------------------------------------------- */

#include "unknowns.h"

#include "atom.h"

using namespace LAMMPS_NS;

namespace {
constexpr int NVEC = 6;
}    // namespace

/* ---------------------------------------------------------------------- */

void Unknowns::init(int dimension)
{
  // 2d moves in the plane and spins about z
  if (dimension == 2) {
    ndof = 3;
    dofs[0] = 0;
    dofs[1] = 1;
    dofs[2] = 5;
  } else {
    ndof = 6;
    for (int d = 0; d < 6; d++) dofs[d] = d;
  }
}

/* ----------------------------------------------------------------------
   by default the inverse mass matrix (globalmass: CG increments exactly
   mass-orthogonal to every mechanism), or each particle's mass matrix
   scaled by its own factor (mass: exact for mechanisms of single
   particles), or the diagonal of C (jacobi)
------------------------------------------------------------------------- */

void Unknowns::precondition(double **diag, int groupbit, int precond, double inertia) const
{
  const int nlocal = atom->nlocal;
  const int *mask = atom->mask;
  const double *rmass = atom->rmass;
  const double *radius = atom->radius;
  for (int i = 0; i < nlocal; i++) {
    const bool ingroup = mask[i] & groupbit;
    const double mi[2] = {rmass[i], inertia * rmass[i] * radius[i] * radius[i]};
    double sdiag = 0.0, smass = 0.0;
    bool live[NVEC];
    for (int d = 0; d < NVEC; d++) {
      bool active = false;
      for (int k = 0; k < ndof; k++)
        if (dofs[k] == d) active = true;
      live[d] = ingroup && active && diag[i][d] > 0.0;
      if (live[d]) {
        sdiag += diag[i][d];
        smass += mi[d / 3];
      }
    }
    for (int d = 0; d < NVEC; d++) {
      if (!live[d]) {
        diag[i][d] = 0.0;
        continue;
      }
      // (CG does not change when the preconditioner is scaled by one number: globalmass is
      // the inverse mass matrix itself)
      if (precond == PC_GLOBALMASS)
        diag[i][d] = 1.0 / mi[d / 3];
      else if (precond == PC_MASS)
        diag[i][d] = smass / (sdiag * mi[d / 3]);
      else
        diag[i][d] = 1.0 / diag[i][d];
    }
  }
}

/* ----------------------------------------------------------------------
   entry i ndof + k is component dofs[k] of atom i; r and s at a frozen
   component carry its force, never read
------------------------------------------------------------------------- */

void Unknowns::load(double *const *minv)
{
  const int nlocal = atom->nlocal;
  const int nall = nlocal + atom->nghost;
  const double *radius = atom->radius;
  double **f = atom->f;
  double **torque = atom->torque;
  const int nact = nlocal * ndof;
  const size_t nvec_all = (size_t) nall * ndof;
  x.assign(nvec_all, 0.0);    // (ghost entries: filled by forward comm before they are read)
  u.assign(nvec_all, 0.0);
  w.assign(nvec_all + ndof, 0.0);
  r.resize(nact);
  p.resize(nact);
  s.resize(nact);
  z.resize(nact);
  wt.resize(nact);
  b.resize(nact);
  for (int i = 0; i < nlocal; i++) {
    const double wspin = 1.0 / (radius[i] * radius[i]);
    for (int k = 0; k < ndof; k++) {
      const int m = dofs[k], o = i * ndof + k;
      const bool live = minv[i][m] != 0.0;
      z[o] = minv[i][m];
      wt[o] = live ? (m < 3 ? 1.0 : wspin) : 0.0;
      b[o] = live ? (m < 3 ? f[i][m] : torque[i][m - 3]) : 0.0;
      r[o] = b[o];
    }
  }
}

SinterCG::Vectors Unknowns::vectors()
{
  return SinterCG::Vectors{
      atom->nlocal * ndof, x.data(), r.data(), u.data(), w.data(), p.data(), s.data(), z.data(),
      wt.data(),           b.data()};
}

/* ---------------------------------------------------------------------- */

void Unknowns::store(double *const *minv, int groupbit) const
{
  const int nlocal = atom->nlocal;
  const int *mask = atom->mask;
  double **v = atom->v;
  double **omega = atom->omega;
  double **f = atom->f;
  double **torque = atom->torque;
  for (int i = 0; i < nlocal; i++) {
    if (!(mask[i] & groupbit)) continue;
    for (int d = 0; d < NVEC; d++) {
      double *vd = d < 3 ? &v[i][d] : &omega[i][d - 3];
      if (minv[i][d] == 0.0) {
        *vd = 0.0;
        continue;
      }
      // (a live component is active: its entry in the CG vectors)
      int k = 0;
      while (dofs[k] != d) k++;
      const int o = i * ndof + k;
      *vd += x[o];
      if (d < 3)
        f[i][d] = r[o];
      else
        torque[i][d - 3] = r[o];
    }
  }
}

/* ---------------------------------------------------------------------- */

double Unknowns::memory_usage() const
{
  const double n =
      (double) (x.capacity() + r.capacity() + u.capacity() + w.capacity() + p.capacity() +
                s.capacity() + z.capacity() + wt.capacity() + b.capacity());
  return n * sizeof(double);
}
