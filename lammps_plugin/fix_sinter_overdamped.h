/* -*- c++ -*- ------------------------------------------------------------
   sinternet: fix sinter/overdamped, the inertia-free integrator of the
   Coble sintering law (pair style sinter/coble).

   fix ID group sinter/overdamped [tol T] [maxiter N] [adaptive A]
                                  [dtmin D] [dtmax D] [growth G] [hfloor H]
                                  [gaps land|floor] [order 1|2] [stoptime T]
                                  [landevery T] [precond mass|globalmass|jacobi]
                                  [inertia I]

   See fix_sinter_overdamped.cpp for the method and the singular modes.

   This file is part of sinternet, distributed under the GNU General Public
   License version 2 or later (see LICENSE).
------------------------------------------------------------------------- */

#ifndef SINTERNET_FIX_SINTER_OVERDAMPED_H
#define SINTERNET_FIX_SINTER_OVERDAMPED_H

#include "fix.h"
#include "sinter_law.h"

#include <vector>

namespace LAMMPS_NS {

class FixSinterOverdamped : public Fix {
 public:
  FixSinterOverdamped(class LAMMPS *, int, char **);
  ~FixSinterOverdamped() override;

  int setmask() override;
  void init() override;
  void setup(int) override;
  void initial_integrate(int) override;
  void final_integrate() override;
  void reset_dt() override {}

  void grow_arrays(int) override;
  void copy_arrays(int, int, int) override;
  void set_arrays(int) override;
  int pack_exchange(int, double *) override;
  int unpack_exchange(int, double *) override;

  double compute_scalar() override;
  double compute_vector(int) override;

  int pack_forward_comm(int, int *, double *, int, int *) override;
  void unpack_forward_comm(int, int, double *) override;
  int pack_reverse_comm(int, int, double *) override;
  void unpack_reverse_comm(int, int *, double *) override;
  double memory_usage() override;

 private:
  // settings
  double tol;       // relative residual (force norm) at which CG stops
  int maxiter;      // CG iterations allowed per step
  int adaptive;     // 1 if the fix chooses the time step
  double alpha;     // max relative change of an overlap (or gap) per step
  double dtmin, dtmax, growth;
  double hfloor;    // overlaps below hfloor R_p count as hfloor R_p in the step control
  double inertia;   // moment of inertia factor (0.4 sphere, 0.5 disc) for the momentum projection
  double stoptime;  // the adaptive step lands on this simulated time (< 0: none)
  double landevery; // ... and on every multiple of this time (0: none)
  int precond;      // PC_MASS: per-particle scaled mass matrix, PC_GLOBALMASS: the mass
                    // matrix itself, PC_JACOBI: the diagonal of C
  int order;        // 1 = explicit Euler, 2 = Adams-Bashforth 2 (variable step)
  int gaps_land;    // 1: a closing gap may close within one step (landing on contact)

  // per-atom, migrating: the velocity of the previous step and whether it exists
  double **vprev;
  double dtprev;    // the step that vprev was used for (0 = none yet)

  class PairSinterCoble *pair;
  int dofs[6], ndof;    // active velocity components: 0..2 = v, 3..5 = omega

  // contacts (and near pairs, for the step control) of the current step
  struct Link {
    int i, j;
    bool jlocal;    // j is owned (newton off: contributions to ghosts are dropped)
    SinterLaw::Contact c;
  };
  std::vector<Link> links;
  struct Gap {
    int i, j;
    double n[3], gap, Rp;
  };
  std::vector<Gap> gaps;

  // per-atom work arrays (owned + ghost), valid within one solve
  int nmax;
  double **xsol;     // solution increment dV
  double **pdir;     // search direction (forward communicated)
  double **qvec;     // C p (reverse communicated)
  double **res;      // residual
  double **dinv;     // inverse Jacobi diagonal, 0 for frozen components
  double *label;     // cluster labels
  // contact clusters (relabelled when the contacts or the atoms' local order change)
  std::vector<int> cluster_of;    // owned atom -> index of its cluster of >= 2 atoms, or -1
  int nclus;                      // number of such clusters
  bool relabel;                   // contacts changed since the last labelling
  double contact_checksum;        // global checksum of the contacting ID pairs
  std::vector<double> xunwrap;    // unwrapped positions of the owned atoms
  std::vector<int> act;       // the unknowns: offsets i * 6 + component of live owned components
  std::vector<double> wgt;    // their weights in the residual norm (1, or 1/R_i^2 for spins)
  int commflag;          // what the comm callbacks move (COMM_DOF, COMM_ALL, COMM_LABEL)
  double **comm_array;   // the array they move
  bool insetup;          // solving in setup(): the first step is not growth-limited

  // diagnostics
  int last_iter;
  double last_residual;
  bigint total_iter;
  double ncontacts, nclusters;
  double last_bnorm;
  int limit_rule;     // what limited the last adaptive step
  double limit_h;     // h / R_p of that pair

  void grow();
  void build_links();
  void forward(double **, int mode);
  void apply(double **in, double **out);
  void solve();
  void label_clusters();
  void project_clusters();
  void choose_dt();
  void set_dt(double);
};

}    // namespace LAMMPS_NS

#endif
