/* -*- c++ -*- ------------------------------------------------------------
   sinternet: the viscous operator of fix sinter/overdamped.

   The contacts of one step (from the pair style's neighbor list), the
   product of the viscous matrix C of Eq. (1a,b) with a vector of
   velocities, and its diagonal.  Everything here is local to one MPI rank:
   the fix moves ghost entries (forward and reverse communication) around
   these calls.  See doc/fix_sinter_overdamped.md.

   This file is part of sinternet, distributed under the GNU General Public
   License version 2 or later (see LICENSE).
------------------------------------------------------------------------- */

#ifndef SINTERNET_VISCOUS_OPERATOR_H
#define SINTERNET_VISCOUS_OPERATOR_H

#include "lmptype.h"
#include "sinter_law.h"

#include <vector>

namespace LAMMPS_NS {

class ViscousOperator {
 public:
  // a contact: owned atom i, owned or ghost atom j
  struct Link {
    int i, j;
    bool jlocal;    // j is owned (newton off: contributions to ghosts are dropped)
    SinterLaw::Contact c;
    int gap = -1;    // gaps implicit: the gap this link was made for (-1: a contact)
  };
  // a near pair without contact (for the step control)
  struct Gap {
    int i, j;
    double n[3], gap, Rp;
    int link = -1;          // gaps implicit: its link for this step (-1: none)
    bool closes = false;    // ... found to close within the step (the step control's rule)
  };
  // where the atoms are and what the contact law needs of them
  struct Atoms {
    double **x;
    const double *radius;
    const int *type;
    const tagint *tag;
    int nlocal, nghost;
  };

  // the contacts (and with want_gaps the near pairs) of the half neighbor list;
  // ndof: entries per atom of the vectors (3 in 2d, 6 in 3d).  Returns the local share of
  // the number of contacts; checksum gets the local share of a checksum of the contacting
  // ID pairs (both change when contacts form or break)
  double build(class NeighList *list, const Atoms &atoms, const class PairSinterCoble &pair,
               int newton, int dimension, int ndof, bool want_gaps, double &checksum);

  // out = C in on the owned atoms (and, with newton on, the ghost shares to be summed back).
  // in: ndof entries per owned and ghost atom; out: one scratch atom more.  Returns this
  // rank's share of in.C in, summed per contact as c_n (g_n.in)^2 + c_t (g_t.in)^2: the
  // curvature the solver uses is a sum of squares, never negative for any geometry
  double apply(const double *in, double *out) const;

  // add the diagonal of C (6 components per atom: v, omega) to diag, owned atoms and, with
  // newton on, ghosts; returns the local share of sum over contacts of F_s^2
  double add_diagonal(double **diag) const;

  // this rank's extremes of the normal viscous coefficients over the contacts, and the
  // contact of the smallest neck a / R_p (link index, -1: no contacts)
  struct Spread {
    double cmin, cmax;
    int smallest;
  };
  Spread spread() const;

  const std::vector<Link> &links() const { return links_; }
  // the normal viscous coefficient of contact k in the product (young contacts' Newton passes)
  void set_normal_viscosity(int k, double cn)
  {
    links_[k].c.cn = cn;
    if (!plane_.empty()) plane_[k].c[0] = cn;
  }
  const std::vector<Gap> &gaps() const { return gaps_; }
  // gaps implicit: gap g closes within the step, as a link with the contact law c (its h < 0,
  // no tangential term) that the product then includes; returns the link's index
  int link_gap(int g, const SinterLaw::Contact &c);
  void set_gap_closes(int g, bool closes) { gaps_[g].closes = closes; }
  double memory_usage() const;

 private:
  std::vector<Link> links_;
  // what the 2d product reads per contact, copied from links_ once per build (one cache line
  // instead of the 112-byte Link)
  std::vector<SinterLaw::PlaneContact> plane_;
  std::vector<Gap> gaps_;
  int newton_ = 0, dimension_ = 2, ndof_ = 3, nlocal_ = 0, nall_ = 0;
};

}    // namespace LAMMPS_NS

#endif
