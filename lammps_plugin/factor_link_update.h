/* -*- c++ -*- ------------------------------------------------------------
   sinternet: precond factor's update for links that a step adds after its
   factorisation (gaps implicit: a gap found to close within the step).  Such
   a link adds c_n u u^T to C, u its normal n on atom i and -n on atom j (no
   tangential term within its step), so the exact inverse of the new C + beta
   M follows from the factor's by the Woodbury identity:
     (A + U D U^T)^-1 = A^-1 - W (D^-1 + U^T W)^-1 W^T,   W = A^-1 U,
   with D the links' c_n (which the Newton passes change: only the small
   capacitance matrix is refactorised then).  The preconditioner stays the
   exact inverse, so it shares the mechanisms of C as a new factor would (the
   m -> 0 limit), without a new factorisation for every round of gaps.

   This file is part of sinternet, distributed under the GNU General Public
   License version 2 or later (see LICENSE).
------------------------------------------------------------------------- */

#ifndef SINTERNET_FACTOR_LINK_UPDATE_H
#define SINTERNET_FACTOR_LINK_UPDATE_H

#include <functional>
#include <vector>

namespace LAMMPS_NS {

class FactorLinkUpdate {
 public:
  // the most links an update takes (beyond: a new factorisation is cheaper)
  static constexpr int MAX_LINKS = 64;
  // one link's column of U on the CG entries (its atoms' translations: at most 4)
  struct Column {
    int n = 0;
    int entry[4];
    double value[4];
  };
  // A^-1 on CG vectors of n entries (the factor's solve; collective)
  using Solve = std::function<void(const double *in, double *out)>;
  // the sums over the ranks of n values
  using Reduce = std::function<void(const double *local, double *global, int n)>;

  void clear();
  bool empty() const { return columns.empty(); }
  int size() const { return (int) columns.size(); }
  // the columns of the added links on this rank's CG entries (the same links in the same
  // order on every rank) and W = A^-1 U (one solve per column); n: the CG entries
  void set(std::vector<Column> cols, const Solve &solve, int n, Reduce sum);
  // the links' c_n now (in the order of set): S = D^-1 + U^T W and its Cholesky factor;
  // false if S is not positive definite (then the caller factorises anew)
  bool set_coefficients(const std::vector<double> &cn);
  // out holds A^-1 in; it becomes (A + U D U^T)^-1 in
  void correct(double *out) const;

 private:
  std::vector<Column> columns;
  int nentries = 0;
  Reduce allsum;
  std::vector<double> w;       // W, column by column (k columns of nentries)
  std::vector<double> g;       // U^T W (k x k, row-major)
  std::vector<double> chol;    // the lower Cholesky factor of S (k x k, row-major)
  double dot_u(int col, const double *x) const;
};

}    // namespace LAMMPS_NS

#endif
