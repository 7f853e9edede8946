/* -*- c++ -*- ------------------------------------------------------------
   sinternet: 'precond factor' of fix sinter/overdamped: CG preconditioned by
   the exact inverse of C + beta M, a sparse block LDL^T factorisation
   (sparse_ldl.h) of the fix's own operator at the current coefficients.

   For every mechanism n of C, (C + beta M) n = beta M n, so P M n = n /
   beta and CG from 0 keeps the increments mass-orthogonal to the mechanisms
   (the m -> 0 limit of explicit DEM) for any beta > 0; rounding along a
   mechanism is amplified by 1 / beta (measured in Python, doc/findings.md:
   a part of 2e-9 to 2e-6 of the solution at shift 1e-9).  The modes of C
   stiffer than beta are solved in a few iterations whatever the size of the
   layer.  2d.  On several MPI ranks each rank factorises its part of the
   layer but for its interface (the atoms that touch another rank's), whose
   Schur complements rank 0 sums and factorises (factor_gather.h): the
   product is the same exact inverse, to rounding, on any number of ranks.

   This file is part of sinternet, distributed under the GNU General Public
   License version 2 or later (see LICENSE).
------------------------------------------------------------------------- */

#ifndef SINTERNET_FACTOR_PRECONDITIONER_H
#define SINTERNET_FACTOR_PRECONDITIONER_H

#include "cg_solver.h"
#include "factor_gather.h"
#include "factor_link_update.h"
#include "pointers.h"
#include "sparse_ldl.h"
#include "unknowns.h"
#include "viscous_operator.h"

#include <array>
#include <functional>
#include <utility>
#include <vector>

namespace LAMMPS_NS {

// the shift after failed solves: a raised shift serves the rest of the step of its failure
// and `hold` steps more (none at first); then the keyword's is tried again.  A failure in the
// first step back doubles the hold (to 1, 2, 4, ...: a layer whose floor stays above tol pays
// one failed solve per doubling); a step through at the keyword's shift resets it.  (Kept for
// the rest of the run, a raise at step 3 of 32 000 discs, tol 1e-8, made the later solves take
// 3-4 times the CG iterations: doc/findings.md.)
struct ShiftHold {
  double raised = 1.0;    // the shift in use over the keyword's
  bigint hold = 0;        // the steps a raised shift serves after the step of its failure
  bigint served = 0;      // ... served so far
  bool back = false;      // this step went back to the keyword's shift
  void new_step();
  void raise(double factor);
};

class FactorPreconditioner : protected Pointers {
 public:
  FactorPreconditioner(class LAMMPS *lmp) : Pointers(lmp), whole(lmp) {}

  bool on = false;          // precond factor was chosen
  double shift = 1.0e-9;    // beta = shift times the largest C_kk / M_kk
  // the fix's reverse communication: one value per atom (owned and ghost), the ghosts' summed
  // onto their owners (collective)
  std::function<void(double *per_atom)> sum_to_owners;
  // CG iterations of one solve with the factor (a solve it has not finished in this many is
  // at the rounding floor of the forces, which the stall test then names)
  static constexpr int MAXITER = 1000;
  // what failures with the factor on large layers have come from (appended to their messages)
  static constexpr const char *LARGE_LAYER_NOTE =
      "; with precond factor on large layers such failures came from the implicit passes of "
      "closing gaps below tol 1e-8 (32 000 discs: 1e-9 is below its floor; doc/findings.md): "
      "raise tol to 1e-8, or use precond globalmass";

  // what the factor needs of the run (init): 2d
  void check_setting();
  // the diagonal of C (summed over ranks, before the preconditioner replaces it): beta of
  // the next factor is shift times its largest C_kk / M_kk over the group (local; the
  // factorisation takes the largest over the ranks)
  void note_diagonal(double *const *diag, const Unknowns &unknowns, int groupbit, double inertia);
  // the positions changed (a new step): the next solve needs a new factor; a raised shift
  // that has served its hold goes back to the keyword's (raise_shift)
  void new_positions();
  // point vec's preconditioner at the factor (renewed if it is no longer valid, updated for
  // gaps linked since: factor_link_update.h; op: the links, unknowns: the entries, groupbit:
  // the fix's group, inertia: I / (m R^2)); returns the solve's iteration limit
  int prepare(SinterCG::Vectors &vec, const ViscousOperator &op, const Unknowns &unknowns,
              int groupbit, double inertia, int maxiter);
  // the iterations the solve took
  void solved(int iter);
  bigint count() const { return factorisations; }
  // the solves served by a Woodbury update of the factor for added links
  bigint updated_solves() const { return updated; }
  // the atoms of the last factor's interface, over all ranks (0 on one rank)
  bigint interface() const { return interface_atoms; }
  // a solve with the factor failed (the rounding of velocities along near-mechanisms, which
  // the factor amplifies by 1 / beta): the shift in use SHIFT_RAISE times larger for a while
  // (ShiftHold), and a new factor; false if that would pass MAX_SHIFT
  bool raise_shift();
  double shift_in_use() const { return shift * held.raised; }
  bigint hold_steps() const { return held.hold; }
  static constexpr double SHIFT_RAISE = 100.0, MAX_SHIFT = 1.0e-4;

 private:
  // a factor whose solve took more than REFRESH_RATIO times the iterations of its first solve
  // plus REFRESH_SLACK is renewed (its coefficients drifted)
  static constexpr int REFRESH_RATIO = 2, REFRESH_SLACK = 10;
  // the largest dense Schur complement of one rank's interface (bytes)
  static constexpr double MAX_SCHUR_BYTES = 2.0e9;
  // this rank's part of C + beta M: its group atoms (blocks by local index: centres, the
  // blocks between them, those that touch another rank's atoms: the interface, kept in the
  // factor) and the blocks of its links to other ranks' atoms (by ID, for rank 0)
  struct Part {
    int nb = 0;
    std::vector<int> p, q;
    std::vector<std::array<double, SinterLDL::BB>> v;
    std::vector<double> x, y;
    std::vector<int> kept;    // the interface's blocks, in the order of the factor's kept
    FactorGather::Share cross;
  };
  SinterLDL::Factor own;            // this rank's part, its interface kept
  SinterLDL::Factor joint;          // rank 0: the interface's Schur complement
  FactorGather whole;               // the interface's matrix and vectors on rank 0
  std::vector<int> entries;         // the CG entries this rank gives the factor (its group atoms)
  std::vector<double> rhs;          // the solve's right-hand side, then its solution (this rank)
  std::vector<double> kept_rhs;     // ... of its interface
  std::vector<double> joint_rhs;    // rank 0: ... of the whole interface
  bigint interface_atoms = 0;       // the interface's atoms over all ranks (0: one rank)
  double local_ratio = 0.0;         // this rank's largest C_kk / M_kk (note_diagonal)
  bool factored = false;            // a factor exists
  bool stale = true;                // the positions changed since the factorisation
  std::vector<long long> keys;      // its links (pair and which coefficients are > 0)
  std::vector<char> live;           // its unknowns (the CG entries with z > 0)
  int fresh_iter = -1;              // the iterations of its first solve (-1: none yet)
  int last_iter = 0;                // ... and of the last
  bigint factorisations = 0;
  FactorLinkUpdate added;                                // the gaps linked since the factorisation
  std::vector<std::pair<tagint, tagint>> added_pairs;    // ... their atoms' IDs, in its order
  bigint updated = 0;
  ShiftHold held;

  // a link's key: the pair of local indices and which of c_n, c_t is positive (-1: neither)
  long long link_key(const ViscousOperator::Link &l) const;
  std::vector<long long> link_keys(const ViscousOperator &op) const;
  // the last solve took far more iterations than the factor's first: its coefficients drifted
  bool drifted() const
  {
    return fresh_iter >= 0 && last_iter > REFRESH_RATIO * fresh_iter + REFRESH_SLACK;
  }
  bool same_entries(const SinterCG::Vectors &vec) const;
  bool still_valid(const SinterCG::Vectors &vec, const ViscousOperator &op) const;
  // the links now are the factor's and gaps linked since (their c_n only): the Woodbury
  // update for those; false if a new factor is needed (factor_added_links.cpp; collective)
  bool update_for_added_links(const SinterCG::Vectors &vec, const ViscousOperator &op,
                              const Unknowns &unknowns, int groupbit);
  bool local_added_links(const SinterCG::Vectors &vec, const ViscousOperator &op,
                         std::vector<double> &mine) const;
  std::vector<FactorLinkUpdate::Column> added_columns(const std::vector<double> &shared,
                                                      const SinterCG::Vectors &vec,
                                                      const Unknowns &unknowns, int groupbit) const;
  // A^-1 in on the CG entries (0 on those that are not live)
  void solve_entries(const double *z, int total, const double *in, double *out);
  void factorize(const SinterCG::Vectors &vec, const ViscousOperator &op, const Unknowns &unknowns,
                 int groupbit, double inertia);
  // this rank's part (blocks by the rows that the operator sums them into), and entries
  Part part(const ViscousOperator &op, const Unknowns &unknowns, int groupbit, double inertia,
            double beta);
  void add_link_block(const ViscousOperator::Link &l, int ao, int co, int bp, int bq,
                      Part &mine) const;
  // this rank's kept interface and its blocks of the Schur complement, for rank 0
  FactorGather::Share interface_share(const Part &mine) const;
  void point_at_solve(SinterCG::Vectors &vec);
};

}    // namespace LAMMPS_NS

#endif
