/* -*- c++ -*- ------------------------------------------------------------
   sinternet: fix sinter/overdamped, the inertia-free integrator of the
   Coble sintering law (pair style sinter/coble).

   fix ID group sinter/overdamped keyword value ...
   (keywords, method and output: doc/fix_sinter_overdamped.md)

   The fix parses its settings, integrates the positions, runs the solve of
   each step and does all the communication; the viscous operator, the CG
   variants, the free clusters and the step control are their own units.

   This file is part of sinternet, distributed under the GNU General Public
   License version 2 or later (see LICENSE).
------------------------------------------------------------------------- */

#ifndef SINTERNET_FIX_SINTER_OVERDAMPED_H
#define SINTERNET_FIX_SINTER_OVERDAMPED_H

#include "factor_preconditioner.h"
#include "fix.h"
#include "free_clusters.h"
#include "solve_checks.h"
#include "step_control.h"
#include "unknowns.h"
#include "viscous_operator.h"
#include "young_contact.h"

#include <vector>

namespace LAMMPS_NS {

// entries per atom of the fix's per-atom arrays vsolved and dinv (v, omega)
constexpr int SINTER_NVEC = 6;

// with young contacts: the balance of the pair's own law at a frame, for the pair's output
// (solve_instant, fix_sinter_overdamped_solve.cpp)
struct InstantBalance {
  double **v = nullptr;         // its velocities (v, omega of owned and ghost atoms)
  bool solving = false;         // solve() is solving it: no young contacts, no closing gaps
  bigint at = -1;               // the step whose balance the pair has
  std::vector<double> start;    // the last step's start (keep_state): solved from after a run
};

class FixSinterOverdamped : public Fix {
 public:
  FixSinterOverdamped(class LAMMPS *, int, char **);
  ~FixSinterOverdamped() override;

  int setmask() override;
  void init() override;
  int modify_param(int, char **) override;
  void setup(int) override;
  void initial_integrate(int) override;
  void final_integrate() override;
  void post_run() override;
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
  enum { COMM_VEC, COMM_ALL, COMM_LABEL, COMM_ONE };
  static constexpr int NPREV = 6, PREV_SET = 3, PREV_SWING = 4;    // (vprev, below)

  // settings and their defaults (the step control's are in steps.set)
  double tol = 1.0e-5;                     // relative residual (force norm) at which CG stops
  int maxiter = 20000, maxpasses = 200;    // CG iterations per step, Newton passes per try
  int adaptive = 1;                        // 1 if the fix chooses the time step
  double neck = 0.01;                      // amin: minimum neck radius / R_p of the viscous terms
  double inertia = 0.4;    // moment of inertia factor (0.4 sphere, 0.5 disc), momentum projection
  int precond = Unknowns::PC_GLOBALMASS;
  FactorPreconditioner factor;    // precond factor (factor.on; factor_preconditioner.h)
  int order = 2;                  // 1 = explicit Euler, 2 = Adams-Bashforth 2 (variable step)

  double **vprev = nullptr;    // per atom, migrating: v of the last step, set?, swing (Swing)
  double dtprev = 0.0;         // the step that vprev was used for (0 = none yet)

  class PairSinterCoble *pair = nullptr;
  int ndof = 0;          // entries per atom of the CG vectors (unknowns.ndof)
  Unknowns unknowns;     // the vectors of the solve
  ViscousOperator op;    // the contacts of the current step and the product C u
  FreeClusters clusters;
  StepControl steps;
  SolveChecks checks;

  // per-atom work arrays (owned + ghost), valid within one solve
  int nmax = 0;
  double **vsolved = nullptr;    // the solved velocities (v, omega; forward communicated)
  double **dinv = nullptr;    // the diagonal of C, then the preconditioner, 0 for frozen components
  bool relabel = true;        // contacts changed since the last labelling
  double contact_checksum = -1.0;    // global checksum of the contacting ID pairs
  int commflag = COMM_VEC;           // what the comm callbacks move (COMM_VEC, COMM_ALL, ...)
  double **comm_array = nullptr;     // the per-atom array they move (COMM_ALL)
  double *comm_vec = nullptr;        // the CG vector they move (ndof per atom; COMM_ONE: 1)
  bool insetup = false;              // solving in setup(): the first step is not growth-limited
  bool warned_large = false;         // the large-layer warnings were considered (once)
  // discs from which a tol above 1e-8 gets the near-mechanism warning (findings: default tol)
  static constexpr bigint LARGE_LAYER = 600;
  InstantBalance instant;

  // young contacts and closing gaps of the step (young_contact.h)
  using Young = YoungContact;
  std::vector<Young> youngs;
  double young_dt = 0.0;       // the step the young contacts are solved for
  bool newton_pass = false;    // solve() on the contacts as they are (no rebuild)
  int last_young = 0, last_newton = 0, closing_gaps = 0;    // (closing within the step)
  std::vector<double> pass_start;    // v, omega, f, torque of the owned atoms before a pass
  std::vector<double> step_start;    // v, omega, f, torque (owned) before the step's first solve
  // f_ID[14], [17], [18]: rounds of passes from V0, for closing gaps, for another dt
  bigint total_newton = 0, v0_starts = 0, gap_rounds = 0, step_retries = 0;

  int last_iter = 0, shift_raises = 0;    // diagnostics (shift_raises: the factor's failures)
  double last_residual = 0.0, last_bnorm = 0.0, ncontacts = 0.0, nclusters = 0.0;
  bigint total_iter = 0;

  void parse_keyword(const std::string &key, const char *val);
  void warn_large_layer();
  void grow();
  void build_links();
  void forward(double **, int mode);
  double apply(double *in, double *out);
  void solve();
  void solve_instant(const std::vector<double> *from = nullptr);
  double assemble_preconditioner();
  void run_cg(double bnorm);
  void label_clusters();
  void share_velocities();
  void choose_dt();
  double young_step_guess();
  Young young_entry(int k) const;
  // gaps implicit (closing_gaps.cpp)
  void link_closing_gaps(double dt);
  bool activate_gaps(double dt);
  void deactivate_gaps();
  void relabel_now();
  void start_passes(double dt, const std::vector<size_t> &pending);
  bool move_to_step_start(double dt);
  void keep_state(std::vector<double> &into) const;
  void restore_state(const std::vector<double> &from, bool velocities);
  void prepare_young(double dt);
  void step_and_young(double guess);
  bool implicit_young(double dt, bool again);
  bool newton_passes(double dt);
  void young_add_normal(const Young &y, double amount);
  double young_hdot(const Young &y) const;
  double young_correction(const Young &y, double dt, double hdot) const;
  double newton_step_length(double dt);
  double young_residual_norm();
  int comm_stride() const;
  double *comm_base();
};

}    // namespace LAMMPS_NS

#endif
