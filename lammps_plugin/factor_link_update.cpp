/* ----------------------------------------------------------------------
   sinternet: precond factor's Woodbury update for links added within a step
   (see factor_link_update.h).

   This file is part of sinternet, distributed under the GNU General Public
   License version 2 or later (see LICENSE).
------------------------------------------------------------------------- */

#include "factor_link_update.h"

#include <cmath>

using namespace LAMMPS_NS;

void FactorLinkUpdate::clear()
{
  columns.clear();
  w.clear();
  g.clear();
  chol.clear();
  nentries = 0;
}

double FactorLinkUpdate::dot_u(int col, const double *x) const
{
  const Column &c = columns[col];
  double sum = 0.0;
  for (int e = 0; e < c.n; e++) sum += c.value[e] * x[c.entry[e]];
  return sum;
}

void FactorLinkUpdate::set(std::vector<Column> cols, const Solve &solve, int n, Reduce sum)
{
  columns = std::move(cols);
  nentries = n;
  allsum = std::move(sum);
  const int k = (int) columns.size();
  w.assign((size_t) k * n, 0.0);
  std::vector<double> u(n, 0.0);
  for (int b = 0; b < k; b++) {
    const Column &c = columns[b];
    for (int e = 0; e < c.n; e++) u[c.entry[e]] += c.value[e];
    solve(u.data(), &w[(size_t) b * n]);
    for (int e = 0; e < c.n; e++) u[c.entry[e]] = 0.0;
  }
  // G = U^T W (summed over the ranks), symmetric in exact arithmetic: its mean with the
  // transpose
  std::vector<double> local((size_t) k * k);
  for (int a = 0; a < k; a++)
    for (int b = 0; b < k; b++) local[(size_t) a * k + b] = dot_u(a, &w[(size_t) b * n]);
  g.assign((size_t) k * k, 0.0);
  allsum(local.data(), g.data(), k * k);
  for (int a = 0; a < k; a++)
    for (int b = 0; b < a; b++) {
      const double m = 0.5 * (g[(size_t) a * k + b] + g[(size_t) b * k + a]);
      g[(size_t) a * k + b] = g[(size_t) b * k + a] = m;
    }
}

bool FactorLinkUpdate::set_coefficients(const std::vector<double> &cn)
{
  const int k = (int) columns.size();
  if ((int) cn.size() != k) return false;
  chol.assign((size_t) k * k, 0.0);
  for (int a = 0; a < k; a++) {
    if (!(cn[a] > 0.0)) return false;
    for (int b = 0; b <= a; b++) {
      double s = g[(size_t) a * k + b] + (a == b ? 1.0 / cn[a] : 0.0);
      for (int c = 0; c < b; c++) s -= chol[(size_t) a * k + c] * chol[(size_t) b * k + c];
      if (a == b) {
        if (!(s > 0.0)) return false;
        chol[(size_t) a * k + a] = std::sqrt(s);
      } else {
        chol[(size_t) a * k + b] = s / chol[(size_t) b * k + b];
      }
    }
  }
  return true;
}

void FactorLinkUpdate::correct(double *out) const
{
  const int k = (int) columns.size();
  if (k == 0) return;
  // t = W^T in = U^T A^-1 in = U^T out; s = S^-1 t; out -= W s
  std::vector<double> t(k), s(k);
  for (int a = 0; a < k; a++) t[a] = dot_u(a, out);
  allsum(t.data(), s.data(), k);
  for (int a = 0; a < k; a++) {
    for (int c = 0; c < a; c++) s[a] -= chol[(size_t) a * k + c] * s[c];
    s[a] /= chol[(size_t) a * k + a];
  }
  for (int a = k - 1; a >= 0; a--) {
    for (int c = a + 1; c < k; c++) s[a] -= chol[(size_t) c * k + a] * s[c];
    s[a] /= chol[(size_t) a * k + a];
  }
  for (int b = 0; b < k; b++) {
    const double *wb = &w[(size_t) b * nentries];
    for (int o = 0; o < nentries; o++) out[o] -= s[b] * wb[o];
  }
}
