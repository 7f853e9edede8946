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
  // what the 2d product C u reads per contact, copied from links once per solve (one cache
  // line instead of the 112-byte Link): the offsets ndof i, ndof j (ndof = 3) of the atoms
  // in the CG vectors, where j's share is added (ndof j, or the scratch slot ndof nall when
  // it is dropped: newton off and j a ghost), and as pairs (one SSE2/NEON register each) n,
  // (c_n, c_t), (l_i, l_j)
  typedef double v2d __attribute__((vector_size(16)));
  struct Link2d {
    int oi, oj, ojw, unused;
    v2d n, c, l;
  };
  std::vector<Link2d> links2d;
  struct Gap {
    int i, j;
    double n[3], gap, Rp;
  };
  std::vector<Gap> gaps;

  // per-atom work arrays (owned + ghost), valid within one solve
  int nmax;
  double **pdir;     // the solved velocities (v, omega; forward communicated)
  double **dinv;     // the diagonal of C, then the preconditioner, 0 for frozen components
  double *label;     // cluster labels
  // CG vectors: ndof entries per atom (the active components dofs[]), contiguous, so that
  // the owned part [0, nlocal ndof) is the vector of the unknowns itself and the loops are
  // plain and vectorisable.  Frozen components have zero preconditioner and weight, so they
  // stay 0 in the iterate and the search directions and never enter a dot product.  The two
  // that apply() reads (x, u) are sized for owned + ghost atoms (the ghost entries are filled
  // by forward comm), its output w for owned + ghost + one scratch atom; the others for the
  // owned atoms.
  std::vector<double> cg_x;     // solution increment dV
  std::vector<double> cg_r;     // residual
  std::vector<double> cg_u;     // preconditioned residual M^-1 r (classic CG: the direction p)
  std::vector<double> cg_w;     // C u (reverse communicated with newton on)
  std::vector<double> cg_p;     // Chronopoulos-Gear: search direction p
  std::vector<double> cg_s;     // Chronopoulos-Gear: s = C p, by recurrence
  std::vector<double> cg_z;     // preconditioner diagonal M^-1, 0 for frozen components
  std::vector<double> cg_wt;    // weights in the residual norm (1, 1/R_i^2 for spins, 0 frozen)
  std::vector<double> cg_b;     // right-hand side (f, torque)
  // contact clusters (relabelled when the contacts or the atoms' local order change)
  std::vector<int> cluster_of;    // owned atom -> index of its cluster of >= 2 atoms, or -1
  int nclus;                      // number of such clusters
  bool relabel;                   // contacts changed since the last labelling
  double contact_checksum;        // global checksum of the contacting ID pairs
  std::vector<double> xunwrap;    // unwrapped positions of the owned atoms
  int commflag;          // what the comm callbacks move (COMM_VEC, COMM_ALL, COMM_LABEL)
  double **comm_array;   // the per-atom array they move (COMM_ALL)
  double *comm_vec;      // the CG vector they move (COMM_VEC: ndof entries per atom)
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
  void apply(double *in, double *out);
  void solve();
  void label_clusters();
  void project_clusters();
  void choose_dt();
  void set_dt(double);
};

}    // namespace LAMMPS_NS

#endif
