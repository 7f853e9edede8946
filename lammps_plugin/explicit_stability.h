/* -*- c++ -*- ------------------------------------------------------------
   sinternet: the explicit stability bound of pair sinter/coble.

   Velocity Verlet of the viscous law Eq. (1) is stable for dt < 2 m_i / S_i
   (m_i / S_i with one contact), S_i = sum over the contacts of atom i of
   max(c_n, 3.5 c_t) (rotation adds R^2 / I = 2.5 / m to the inverse mass):
   the bound of sinternet.stability, which the driver's guard applies before
   a run.  The bound shrinks as the necks grow, and past it the run need not
   blow up: it may go on, wrong (8 000 discs at m = 1e5 kg: 15 % off in the
   overlaps, without a word).  So the pair style checks it during the run,
   every CHECK_EVERY steps, unless fix sinter/overdamped integrates (no
   inertia), and warns once per run, naming the step and mass that work.

   This file is part of sinternet, distributed under the GNU General Public
   License version 2 or later (see LICENSE).
------------------------------------------------------------------------- */

#ifndef SINTERNET_EXPLICIT_STABILITY_H
#define SINTERNET_EXPLICIT_STABILITY_H

#include "pointers.h"

namespace LAMMPS_NS {

class ExplicitStability : protected Pointers {
 public:
  ExplicitStability(class LAMMPS *lmp) : Pointers(lmp) {}
  ~ExplicitStability() override;

  static constexpr int CHECK_EVERY = 1000;
  // the tangential coefficient's weight in S_i (rotation)
  static constexpr double TANGENTIAL_WEIGHT = 3.5;

  // a new run (init_style): the check is on unless fix sinter/overdamped integrates
  void init();
  // whether this compute() collects the sums (and clears them for nall atoms)
  bool begin(int nall);
  // a contact of atoms i and j with viscous coefficients cn, ct (j's share too if both)
  void add(int i, int j, double cn, double ct, bool both)
  {
    const double c = cn > TANGENTIAL_WEIGHT * ct ? cn : TANGENTIAL_WEIGHT * ct;
    sz[i][0] += c;
    sz[i][1] += 1.0;
    if (both) {
      sz[j][0] += c;
      sz[j][1] += 1.0;
    }
  }
  // the sums of ghost atoms, for the pair's reverse communication (2 values per atom)
  double **sums() { return sz; }
  // after the reverse communication: the bound over all ranks, a warning if dt passes it
  // (collective)
  void check();
  double memory_usage() const { return 2.0 * nmax * sizeof(double); }

 private:
  double **sz = nullptr;    // per atom: S_i and the number of contacts
  int nmax = 0;
  bool on = false, warned = false, collecting = false;
};

}    // namespace LAMMPS_NS

#endif
