/* ----------------------------------------------------------------------
   sinternet: the viscous operator of fix sinter/overdamped (see
   viscous_operator.h and doc/fix_sinter_overdamped.md).

   This file is part of sinternet, distributed under the GNU General Public
   License version 2 or later (see LICENSE).
------------------------------------------------------------------------- */

#include "viscous_operator.h"

#include "neigh_list.h"
#include "pair_sinter_coble.h"

#include <algorithm>
#include <cmath>
#include <limits>

using namespace LAMMPS_NS;

namespace {
constexpr int NVEC = 6;
}    // namespace

/* ---------------------------------------------------------------------- */

double ViscousOperator::build(NeighList *list, const Atoms &atoms, const PairSinterCoble &pair,
                              int newton, int dimension, int ndof, bool want_gaps, double &checksum)
{
  links_.clear();
  plane_.clear();
  gaps_.clear();
  newton_ = newton;
  dimension_ = dimension;
  ndof_ = ndof;
  nlocal_ = atoms.nlocal;
  nall_ = atoms.nlocal + atoms.nghost;

  double **x = atoms.x;
  const double *radius = atoms.radius;
  const int *type = atoms.type;
  const double amin = pair.neck_min();
  const int inum = list->inum;
  const int *ilist = list->ilist;
  const int *numneigh = list->numneigh;
  int **firstneigh = list->firstneigh;

  double count = 0.0;
  checksum = 0.0;
  for (int ii = 0; ii < inum; ii++) {
    const int i = ilist[ii];
    const int *jlist = firstneigh[i];
    for (int jj = 0; jj < numneigh[i]; jj++) {
      const int j = jlist[jj] & NEIGHMASK;
      const double del[3] = {x[i][0] - x[j][0], x[i][1] - x[j][1], x[i][2] - x[j][2]};
      const double rsq = del[0] * del[0] + del[1] * del[1] + del[2] * del[2];
      if (rsq == 0.0) continue;
      const double radsum = radius[i] + radius[j];
      const double r = std::sqrt(rsq);
      if (rsq < radsum * radsum) {
        Link l;
        l.i = i;
        l.j = j;
        l.jlocal = j < nlocal_;
        SinterLaw::contact(pair.coeffs(type[i], type[j]), del, r, radius[i], radius[j], amin, l.c);
        links_.push_back(l);
        const double share = (newton || l.jlocal) ? 1.0 : 0.5;
        count += share;
        const tagint ta = std::min(atoms.tag[i], atoms.tag[j]);
        const tagint tb = std::max(atoms.tag[i], atoms.tag[j]);
        const double hsh = (double) ((ta * 1000003 + tb) % 1048573);
        checksum += share * hsh;
      } else if (want_gaps) {
        Gap g;
        g.i = i;
        g.j = j;
        for (int k = 0; k < 3; k++) g.n[k] = del[k] / r;
        g.gap = r - radsum;
        g.Rp = 2.0 * radius[i] * radius[j] / radsum;
        gaps_.push_back(g);
      }
    }
  }

  // the compact copy for the 2d product (j's share goes to the scratch slot nall if dropped)
  if (dimension == 2) {
    plane_.resize(links_.size());
    for (size_t k = 0; k < links_.size(); k++) {
      const Link &l = links_[k];
      plane_[k] = SinterLaw::plane_contact(l.c, ndof * l.i, ndof * l.j,
                                           ndof * ((newton || l.jlocal) ? l.j : nall_));
    }
  }
  return count;
}

/* ---------------------------------------------------------------------- */

int ViscousOperator::link_gap(int g, const SinterLaw::Contact &c)
{
  Gap &gap = gaps_[g];
  Link l;
  l.i = gap.i;
  l.j = gap.j;
  l.jlocal = gap.j < nlocal_;
  l.c = c;
  l.gap = g;
  links_.push_back(l);
  if (dimension_ == 2)
    plane_.push_back(SinterLaw::plane_contact(l.c, ndof_ * l.i, ndof_ * l.j,
                                              ndof_ * ((newton_ || l.jlocal) ? l.j : nall_)));
  gap.link = (int) links_.size() - 1;
  return gap.link;
}

/* ----------------------------------------------------------------------
   out = C in.  Clears only what is summed into: the owned atoms, the ghosts
   with newton on, the scratch slot.  (Frozen components of out are not
   read by the solver: their weight and preconditioner are 0.)
------------------------------------------------------------------------- */

double ViscousOperator::apply(const double *in, double *out) const
{
  double form = 0.0;
  const int ndof = ndof_;
  if (newton_) {
    std::fill(out, out + (size_t) (nall_ + 1) * ndof, 0.0);
  } else {
    std::fill(out, out + (size_t) nlocal_ * ndof, 0.0);
    std::fill(out + (size_t) nall_ * ndof, out + (size_t) (nall_ + 1) * ndof, 0.0);
  }

  if (dimension_ == 2) {
    // j's share goes to the offset ojw (the scratch slot when dropped): no branch
    const SinterLaw::PlaneContact *const L = plane_.data();
    const int nl = (int) plane_.size();
    for (int k = 0; k < nl; k++) {
      const double q = SinterLaw::plane_viscous_add(L[k], in, out);
      form += L[k].half ? 0.5 * q : q;
    }
  } else {
    // 3d: entries v (3), omega (3) per atom
    double fi[3], ti[3], tj[3];
    for (const Link &l : links_) {
      const double *vi = in + NVEC * l.i, *vj = in + NVEC * l.j;
      const double q = SinterLaw::viscous_forces(l.c, vi, vj, vi + 3, vj + 3, fi, ti, tj);
      form += (newton_ || l.jlocal) ? q : 0.5 * q;
      // C V = - (viscous forces and torques)
      double *oi = out + NVEC * l.i;
      for (int k = 0; k < 3; k++) {
        oi[k] -= fi[k];
        oi[3 + k] -= ti[k];
      }
      if (newton_ || l.jlocal) {
        double *oj = out + NVEC * l.j;
        for (int k = 0; k < 3; k++) {
          oj[k] += fi[k];
          oj[3 + k] -= tj[k];
        }
      }
    }
  }
  return form;
}

/* ---------------------------------------------------------------------- */

double ViscousOperator::add_diagonal(double **diag) const
{
  double fs2 = 0.0;
  double dv[3], dwi[3], dwj[3];
  for (const Link &l : links_) {
    SinterLaw::viscous_diagonal(l.c, dv, dwi, dwj);
    for (int k = 0; k < 3; k++) {
      diag[l.i][k] += dv[k];
      diag[l.i][3 + k] += dwi[k];
    }
    if (newton_ || l.jlocal) {
      for (int k = 0; k < 3; k++) {
        diag[l.j][k] += dv[k];
        diag[l.j][3 + k] += dwj[k];
      }
    }
    fs2 += l.c.Fs * l.c.Fs * ((newton_ || l.jlocal) ? 1.0 : 0.5);
  }
  return fs2;
}

/* ---------------------------------------------------------------------- */

double ViscousOperator::memory_usage() const
{
  return (double) links_.capacity() * sizeof(Link) +
      (double) plane_.capacity() * sizeof(SinterLaw::PlaneContact) +
      (double) gaps_.capacity() * sizeof(Gap);
}

/* ---------------------------------------------------------------------- */

ViscousOperator::Spread ViscousOperator::spread() const
{
  Spread s{std::numeric_limits<double>::infinity(), 0.0, -1};
  double amin = std::numeric_limits<double>::infinity();
  for (size_t k = 0; k < links_.size(); k++) {
    const SinterLaw::Contact &c = links_[k].c;
    if (!(c.h > 0.0)) continue;    // (a gap closing within the step: no neck yet)
    s.cmin = std::min(s.cmin, c.cn);
    s.cmax = std::max(s.cmax, c.cn);
    if (c.a / c.Rp < amin) {
      amin = c.a / c.Rp;
      s.smallest = (int) k;
    }
  }
  return s;
}
