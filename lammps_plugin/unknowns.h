/* -*- c++ -*- ------------------------------------------------------------
   sinternet: the unknowns of the solve of fix sinter/overdamped.

   The map between the per-atom arrays of LAMMPS (v, omega, f, torque) and
   the contiguous vectors of CG: ndof entries per atom (the active velocity
   components dofs[]: v_x, v_y, omega_z in 2d, all six in 3d), so that the
   owned part [0, nlocal ndof) is the vector of the unknowns itself and the
   loops are plain and vectorisable.  A component is an unknown ("live")
   where the diagonal of C is positive on an atom of the group; the others
   are frozen: zero preconditioner and weight, so they stay 0 in the iterate
   and the search directions and never enter a dot product.

   This file is part of sinternet, distributed under the GNU General Public
   License version 2 or later (see LICENSE).
------------------------------------------------------------------------- */

#ifndef SINTERNET_UNKNOWNS_H
#define SINTERNET_UNKNOWNS_H

#include "cg_solver.h"
#include "pointers.h"

#include <vector>

namespace LAMMPS_NS {

class Unknowns : protected Pointers {
 public:
  enum Precond { PC_JACOBI, PC_MASS, PC_GLOBALMASS };

  Unknowns(class LAMMPS *lmp) : Pointers(lmp), ndof(0), dofs{0, 0, 0, 0, 0, 0} {}

  void init(int dimension);    // the active components

  // diag: the diagonal of C (6 per atom, summed over ranks) on entry, the preconditioner
  // M^-1 on exit (0 for components that are not unknowns), owned atoms
  void precondition(double **diag, int groupbit, int precond, double inertia) const;

  // the vectors of C x = b (f, torque), from x = 0, for the preconditioner minv
  void load(double *const *minv);
  SinterCG::Vectors vectors();
  // V += x on the live components of group atoms, frozen ones 0; f, torque = the residual
  void store(double *const *minv, int groupbit) const;

  double memory_usage() const;

  int ndof;       // entries per atom
  int dofs[6];    // the velocity components of the entries: 0..2 = v, 3..5 = omega

  // the operator reads x and u at owned + ghost atoms (ghost entries filled by forward comm)
  // and writes w at owned + ghost + one scratch atom; the others hold the owned atoms
  std::vector<double> x;     // solution increment dV
  std::vector<double> r;     // residual
  std::vector<double> u;     // preconditioned residual M^-1 r (classic CG: the direction p)
  std::vector<double> w;     // C u (reverse communicated with newton on)
  std::vector<double> p;     // Chronopoulos-Gear: search direction p
  std::vector<double> s;     // Chronopoulos-Gear: s = C p, by recurrence
  std::vector<double> z;     // preconditioner diagonal M^-1, 0 for frozen components
  std::vector<double> wt;    // weights in the residual norm (1, 1/R_i^2 for spins, 0 frozen)
  std::vector<double> b;     // right-hand side (f, torque)
};

}    // namespace LAMMPS_NS

#endif
