/* -*- c++ -*- ------------------------------------------------------------
   sinternet: pair style sinter/coble (Coble-growth sintering contact law).

   pair_style sinter/coble [amin A]
   pair_coeff I J temperature T dDb0 D Qb Q gamma G omega O eta E

   This file is part of sinternet, distributed under the GNU General Public
   License version 2 or later (see LICENSE).
------------------------------------------------------------------------- */

#ifndef SINTERNET_PAIR_SINTER_COBLE_H
#define SINTERNET_PAIR_SINTER_COBLE_H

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

  // used by fix sinter/overdamped: coefficients of a type pair and the
  // regularisation of the viscous coefficients, shared with the explicit path
  const SinterLaw::Coeffs &coeffs(int itype, int jtype) const { return law[itype][jtype]; }
  double neck_min() const { return amin; }
  class NeighList *neighbor_list() const { return list; }
  // single() evaluates the law with the velocities kept here: those of the last compute(),
  // or, after fix sinter/overdamped's solve, the solved ones (owned and ghost atoms alike)
  void cache_velocities();

 protected:
  double amin;    // minimum neck radius in units of R_p (viscous terms only)

  // per type pair: the pair_coeff values and what is derived from them
  double **temperature, **dDb0, **Qb, **gamma, **omega, **eta;
  SinterLaw::Coeffs **law;
  double *maxrad;     // largest radius of each type (for the neighbor cutoff)
  double **vcache;    // v and omega of owned + ghost atoms at the last cache_velocities()
  int vcache_max, vcache_n;
  bigint vcache_step;

  void allocate();
  SinterLaw::Material material(int i, int j) const;
};

}    // namespace LAMMPS_NS

#endif
