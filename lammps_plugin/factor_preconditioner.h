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
   layer.  One rank, 2d, no ghost atoms (no periodic x or y).

   This file is part of sinternet, distributed under the GNU General Public
   License version 2 or later (see LICENSE).
------------------------------------------------------------------------- */

#ifndef SINTERNET_FACTOR_PRECONDITIONER_H
#define SINTERNET_FACTOR_PRECONDITIONER_H

#include "cg_solver.h"
#include "pointers.h"
#include "sparse_ldl.h"
#include "unknowns.h"
#include "viscous_operator.h"

#include <vector>

namespace LAMMPS_NS {

class FactorPreconditioner : protected Pointers {
 public:
  FactorPreconditioner(class LAMMPS *lmp) : Pointers(lmp) {}

  bool on = false;          // precond factor was chosen
  double shift = 1.0e-9;    // beta = shift times the largest C_kk / M_kk
  // CG iterations of one solve with the factor (a solve it has not finished in this many is
  // at the rounding floor of the forces, which the stall test then names)
  static constexpr int MAXITER = 1000;
  // what failures with the factor on large layers have come from (appended to their messages)
  static constexpr const char *LARGE_LAYER_NOTE =
      "; with precond factor on large layers such failures came from the implicit passes of "
      "closing gaps below tol 1e-8 (32 000 discs: 1e-9 is below its floor; doc/findings.md): "
      "raise tol to 1e-8, or use precond globalmass";

  // what the factor needs of the run (init): one rank, 2d, x and y not periodic
  void check_setting();
  // the positions changed (a new step): the next solve needs a new factor
  void new_positions() { stale = true; }
  // point vec's preconditioner at the factor (renewed if it is no longer valid; op: the
  // links, unknowns: the entries, groupbit: the fix's group, inertia: I / (m R^2)); returns
  // the solve's iteration limit
  int prepare(SinterCG::Vectors &vec, const ViscousOperator &op, const Unknowns &unknowns,
              int groupbit, double inertia, int maxiter);
  // the iterations the solve took
  void solved(int iter);
  bigint count() const { return factorisations; }
  // a solve with the factor failed (the rounding of velocities along near-mechanisms, which
  // the factor amplifies by 1 / beta): the shift in use SHIFT_RAISE times larger for the rest
  // of the run, and a new factor; false if that would pass MAX_SHIFT
  bool raise_shift();
  double shift_in_use() const { return shift * raised; }
  static constexpr double SHIFT_RAISE = 100.0, MAX_SHIFT = 1.0e-4;

 private:
  // a factor whose solve took more than REFRESH_RATIO times the iterations of its first solve
  // plus REFRESH_SLACK is renewed (its coefficients drifted)
  static constexpr int REFRESH_RATIO = 2, REFRESH_SLACK = 10;
  SinterLDL::Factor ldl;
  std::vector<int> entries;       // the CG entries the factor holds (the group's atoms)
  std::vector<int> slot;          // CG entry -> its place in the factor (-1: none)
  std::vector<double> rhs;        // the solve's right-hand side, then its solution
  bool stale = true;              // the positions changed since the factorisation
  std::vector<long long> keys;    // its links (pair and which coefficients are > 0)
  std::vector<char> live;         // its unknowns (the CG entries with z > 0)
  int fresh_iter = -1;            // the iterations of its first solve (-1: none yet)
  int last_iter = 0;              // ... and of the last
  bigint factorisations = 0;
  double raised = 1.0;    // the shift in use over the keyword's

  std::vector<long long> link_keys(const ViscousOperator &op) const;
  bool still_valid(const SinterCG::Vectors &vec, const ViscousOperator &op) const;
  void factorize(const SinterCG::Vectors &vec, const ViscousOperator &op, const Unknowns &unknowns,
                 int groupbit, double inertia);
  std::vector<int> order(const std::vector<std::vector<int>> &near, int nd) const;
  void point_at_solve(SinterCG::Vectors &vec);
};

}    // namespace LAMMPS_NS

#endif
