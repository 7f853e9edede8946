/* -*- c++ -*- ------------------------------------------------------------
   sinternet: the checks around the solve of fix sinter/overdamped.

   Before the solve: forces that the inertia-free balance cannot balance
   (on a component that no contact resists, or a net force on a free
   cluster) stop the run with an error that names them.  After a failed
   solve: an error that names its cause (the conditioning of the viscous
   matrix, a direction no contact resists, the iteration limit).

   This file is part of sinternet, distributed under the GNU General Public
   License version 2 or later (see LICENSE).
------------------------------------------------------------------------- */

#ifndef SINTERNET_SOLVE_CHECKS_H
#define SINTERNET_SOLVE_CHECKS_H

#include "cg_solver.h"
#include "free_clusters.h"
#include "pointers.h"
#include "unknowns.h"
#include "viscous_operator.h"

#include <string>

namespace LAMMPS_NS {

class SolveChecks : protected Pointers {
 public:
  SolveChecks(class LAMMPS *lmp) : Pointers(lmp) {}

  // scale: the force below which an unbalanced force is within the solver tolerance (tol
  // times rms_force, the RMS sintering force of a contact).  A free cluster's net force
  // above scale is an error, unless it is below ROUNDING_SHARE of rms_force (what rounding
  // of large, cancelling viscous terms leaves): then the part of f and torque along the
  // clusters' rigid motions is removed (mass-weighted), and the first removal reported
  void consistent(const Unknowns &unknowns, double *const *minv, int groupbit,
                  FreeClusters &clusters, double scale, double rms_force, double inertia,
                  const char *note = "");
  double rounding_removed = 0.0;        // the largest net force removed, in RMS sintering forces
  bool frozen_rounding_seen = false;    // a contactless disc's rounding force was reported

  // the error of a failed solve; neck: the minimum neck radius / R_p of the viscous terms;
  // factor_limit: maxiter is precond factor's own cap, not the keyword's
  void failure(const SinterCG::Result &res, double bnorm, double tol, int maxiter,
               const ViscousOperator &op, double neck, bool factor_limit = false);
  // the error of a solve that precond factor failed at every shift up to shift (its rounding
  // along near-mechanisms; the shift was raised after each failure); best: the least residual
  // norm of the attempts
  void factor_failure(const SinterCG::Result &res, double bnorm, double tol, double shift,
                      double best);
  // how a failed solve failed ("diverged", "did not converge", ...)
  static const char *failed_as(const SinterCG::Result &res);

  // atoms whose velocity keeps reversing: per atom a decaying count f of the steps whose
  // velocity reversed that of the step before, and a decaying path p (in radii) of its
  // steps; an atom swings when f >= SWING_FLIPS and p > SWING_PATH (a bent bridge of necks
  // held at both ends, which straightens and the step throws across: doc/findings.md); the
  // first step with one is reported
  struct Swing {
    static constexpr double DECAY = 0.85, SWING_FLIPS = 2.5, SWING_PATH = 0.02;
    int count = 0;
    double worst = 0.0;
    tagint worst_tag = 0;
    // state: f, p of the atom; d: its displacement of this step; v, vprev: its velocities
    // of this step and of the step before
    void add(double *state, const double *d, const double *v, const double *vprev, double radius,
             tagint tag);
  };
  void swinging(const Swing &mine);
  bool swing_seen = false;

 private:
  // a sentence on the conditioning of C when it explains a failure ("" otherwise)
  std::string conditioning(const ViscousOperator &op, double neck, bool always);
};

}    // namespace LAMMPS_NS

#endif
