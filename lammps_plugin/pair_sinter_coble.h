/* -*- c++ -*- ------------------------------------------------------------
   sinternet: pair style sinter/coble (Coble-growth sintering contact law).

   pair_style sinter/coble [amin A]
   pair_coeff I J temperature T dDb0 D Qb Q gamma G omega O eta E

   This file is part of sinternet, distributed under the GNU General Public
   License version 2 or later (see LICENSE).
------------------------------------------------------------------------- */

#ifndef SINTERNET_PAIR_SINTER_COBLE_H
#define SINTERNET_PAIR_SINTER_COBLE_H

#include "explicit_stability.h"
#include "pair.h"
#include "sinter_law.h"

namespace LAMMPS_NS {

class PairSinterCoble : public Pair {
 public:
  PairSinterCoble(class LAMMPS *);
  ~PairSinterCoble() override;

  void compute(int, int) override;
  void settings(int, char **) override;
  void coeff(int, char **) override;
  void init_style() override;
  double init_one(int, int) override;
  double single(int, int, int, int, double, double, double, double &) override;
  void write_restart(FILE *) override;
  void read_restart(FILE *) override;
  void write_restart_settings(FILE *) override;
  void read_restart_settings(FILE *) override;
  void *extract(const char *, int &) override;
  double memory_usage() override;
  int pack_reverse_comm(int, int, double *) override;
  void unpack_reverse_comm(int, int *, double *) override;

  // used by fix sinter/overdamped: coefficients of a type pair and the
  // regularisation of the viscous coefficients, shared with the explicit path
  const SinterLaw::Coeffs &coeffs(int itype, int jtype) const { return law[itype][jtype]; }
  // the minimum neck radius of the viscous terms: the style's amin, or the floor that fix
  // sinter/overdamped sets if larger (set_neck_floor(0): none)
  double neck_min() const { return amin > neck_floor ? amin : neck_floor; }
  void set_neck_floor(double a) { neck_floor = a; }
  class NeighList *neighbor_list() const { return list; }
  // single() evaluates the law with the velocities kept here: those of the last compute(),
  // or, after fix sinter/overdamped's solve, the solved ones (owned and ghost atoms alike)
  void cache_velocities();
  // ... or these (v in columns 0-2, omega in 3-5, owned and ghost atoms): fix
  // sinter/overdamped's instantaneous balance on the steps with dump output
  void cache_velocities(double *const *vw);

 protected:
  double amin;          // minimum neck radius in units of R_p (viscous terms only)
  double neck_floor;    // ... raised to this by fix sinter/overdamped (0: none)

  // per type pair: the pair_coeff values and what is derived from them
  double **temperature, **dDb0, **Qb, **gamma, **omega, **eta;
  SinterLaw::Coeffs **law;
  double *maxrad;     // largest radius of each type (for the neighbor cutoff)
  double **vcache;    // v and omega of owned + ghost atoms at the last cache_velocities()
  int vcache_max, vcache_n;
  void grow_vcache(int nall);
  bigint vcache_step;
  ExplicitStability stability;    // the explicit stability bound during the run

  void allocate();
  SinterLaw::Material material(int i, int j) const;
};

}    // namespace LAMMPS_NS

#endif
