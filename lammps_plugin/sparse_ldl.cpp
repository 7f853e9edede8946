/* ----------------------------------------------------------------------
   sinternet: sparse block LDL^T and a nested-dissection ordering (see
   sparse_ldl.h).

   This file is part of sinternet, distributed under the GNU General Public
   License version 2 or later (see LICENSE).
------------------------------------------------------------------------- */

#include "sparse_ldl.h"

#include <algorithm>
#include <cmath>
#include <cstring>

using namespace SinterLDL;

namespace {
constexpr int LEAF = 64;    // particles below which a set is ordered as it is

struct Dissection {
  const std::vector<double> &x, &y;
  const std::vector<int> &adj_ptr, &adj;
  std::vector<int> order, side, stamp;
  int clock = 0;

  void run(std::vector<int> set)
  {
    if ((int) set.size() <= LEAF) {
      order.insert(order.end(), set.begin(), set.end());
      return;
    }
    double lo[2] = {INFINITY, INFINITY}, hi[2] = {-INFINITY, -INFINITY};
    for (int p : set) {
      lo[0] = std::min(lo[0], x[p]);
      hi[0] = std::max(hi[0], x[p]);
      lo[1] = std::min(lo[1], y[p]);
      hi[1] = std::max(hi[1], y[p]);
    }
    const std::vector<double> &c = hi[0] - lo[0] >= hi[1] - lo[1] ? x : y;
    const auto mid = set.begin() + set.size() / 2;
    std::nth_element(set.begin(), mid, set.end(), [&c](int a, int b) { return c[a] < c[b]; });
    const int now = ++clock;
    for (auto it = set.begin(); it != set.end(); ++it) {
      stamp[*it] = now;
      side[*it] = it < mid ? 0 : 1;
    }
    std::vector<int> first, second(mid, set.end()), separator;
    for (auto it = set.begin(); it != mid; ++it) {
      bool cut = false;
      for (int k = adj_ptr[*it]; k < adj_ptr[*it + 1] && !cut; k++)
        cut = stamp[adj[k]] == now && side[adj[k]] == 1;
      (cut ? separator : first).push_back(*it);
    }
    run(std::move(first));
    run(std::move(second));
    order.insert(order.end(), separator.begin(), separator.end());
  }
};
}    // namespace

std::vector<int> SinterLDL::nested_dissection(const std::vector<double> &x,
                                              const std::vector<double> &y,
                                              const std::vector<int> &adj_ptr,
                                              const std::vector<int> &adj)
{
  const int n = (int) x.size();
  Dissection nd{x, y, adj_ptr, adj, {}, std::vector<int>(n, 0), std::vector<int>(n, 0)};
  nd.order.reserve(n);
  std::vector<int> all(n);
  for (int p = 0; p < n; p++) all[p] = p;
  nd.run(std::move(all));
  return nd.order;
}

namespace {
// c -= a b; c = a^T b (3 x 3, row-major)
inline void mul_sub(const double *a, const double *b, double *c)
{
  for (int r = 0; r < B; r++)
    for (int q = 0; q < B; q++)
      c[r * B + q] -= a[r * B] * b[q] + a[r * B + 1] * b[B + q] + a[r * B + 2] * b[2 * B + q];
}
inline void transpose_mul(const double *a, const double *b, double *c)
{
  for (int r = 0; r < B; r++)
    for (int q = 0; q < B; q++)
      c[r * B + q] = a[r] * b[q] + a[B + r] * b[B + q] + a[2 * B + r] * b[2 * B + q];
}

// the Cholesky factor l (lower, row-major) of a symmetric 3 x 3 block; false if the block is
// not positive definite
bool cholesky(const double *a, double *l)
{
  for (int e = 0; e < BB; e++) l[e] = 0.0;
  for (int j = 0; j < B; j++) {
    double d = a[j * B + j];
    for (int k = 0; k < j; k++) d -= l[j * B + k] * l[j * B + k];
    if (!(d > 0.0) || !std::isfinite(d)) return false;
    l[j * B + j] = std::sqrt(d);
    for (int i = j + 1; i < B; i++) {
      double v = a[i * B + j];
      for (int k = 0; k < j; k++) v -= l[i * B + k] * l[j * B + k];
      l[i * B + j] = v / l[j * B + j];
    }
  }
  return true;
}

// x = l^-1 x and x = l^-T x for the columns of a 3 x 3 block x (stride 'cols' 3) or a
// vector (cols 1)
inline void lower_solve(const double *l, double *x, int cols)
{
  for (int c = 0; c < cols; c++)
    for (int i = 0; i < B; i++) {
      double v = x[i * cols + c];
      for (int k = 0; k < i; k++) v -= l[i * B + k] * x[k * cols + c];
      x[i * cols + c] = v / l[i * B + i];
    }
}
inline void upper_solve(const double *l, double *x, int cols)
{
  for (int c = 0; c < cols; c++)
    for (int i = B - 1; i >= 0; i--) {
      double v = x[i * cols + c];
      for (int k = i + 1; k < B; k++) v -= l[k * B + i] * x[k * cols + c];
      x[i * cols + c] = v / l[i * B + i];
    }
}
}    // namespace

/* ----------------------------------------------------------------------
   the upper block triangle of P A P^T by block columns (blocks of a column
   in any order; duplicates are summed by the factorisation)
------------------------------------------------------------------------- */

void Factor::permute(const std::vector<int> &col_ptr, const std::vector<int> &row,
                     const std::vector<double> &value, std::vector<int> &cp, std::vector<int> &ri,
                     std::vector<double> &vx) const
{
  cp.assign(n + 1, 0);
  for (int j = 0; j < n; j++)
    for (int p = col_ptr[j]; p < col_ptr[j + 1]; p++) cp[std::max(inv[row[p]], inv[j]) + 1]++;
  for (int k = 0; k < n; k++) cp[k + 1] += cp[k];
  std::vector<int> next(cp.begin(), cp.end() - 1);
  ri.resize(cp[n]);
  vx.resize((size_t) cp[n] * BB);
  for (int j = 0; j < n; j++)
    for (int p = col_ptr[j]; p < col_ptr[j + 1]; p++) {
      const int a = inv[row[p]], b = inv[j];
      const int q = next[std::max(a, b)]++;
      ri[q] = std::min(a, b);
      const double *src = &value[(size_t) p * BB];
      double *dst = &vx[(size_t) q * BB];
      for (int r = 0; r < B; r++)
        for (int c = 0; c < B; c++) dst[r * B + c] = a <= b ? src[r * B + c] : src[c * B + r];
    }
}

/* ----------------------------------------------------------------------
   the elimination tree and the block column counts of L (in lp); the
   paths stop at the kept blocks (never eliminated: no column of L)
------------------------------------------------------------------------- */

void Factor::symbolic(const std::vector<int> &cp, const std::vector<int> &ri,
                      std::vector<int> &parent)
{
  parent.assign(n, -1);
  std::vector<int> flag(n), count(n, 0);
  for (int k = 0; k < n; k++) {
    flag[k] = k;
    for (int p = cp[k]; p < cp[k + 1]; p++)
      for (int i = ri[p]; i < k && i < ne && flag[i] != k; i = parent[i]) {
        if (parent[i] == -1) parent[i] = k;
        count[i]++;
        flag[i] = k;
      }
  }
  lp.assign(n + 1, 0);
  for (int k = 0; k < n; k++) lp[k + 1] = lp[k] + count[k];
}

/* ----------------------------------------------------------------------
   block row k of L: Y_i = D_i L(k, i)^T from the triangular solve along the
   reach of A's block column k, L(k, i) = Y_i^T D_i^-1, and
   D_k = A(k, k) - sum_i L(k, i) Y_i
------------------------------------------------------------------------- */

bool Factor::factorize(int nn, const std::vector<int> &col_ptr, const std::vector<int> &row,
                       const std::vector<double> &value, const std::vector<int> &order, int keep)
{
  n = nn;
  nkeep = keep;
  ne = n - nkeep;
  bad = -1;
  perm = order;
  inv.assign(n, 0);
  for (int k = 0; k < n; k++) inv[perm[k]] = k;
  std::vector<int> cp, ri, parent;
  std::vector<double> vx;
  permute(col_ptr, row, value, cp, ri, vx);
  symbolic(cp, ri, parent);
  li.assign(lp[n], 0);
  lx.assign((size_t) lp[n] * BB, 0.0);
  dl.assign((size_t) n * BB, 0.0);
  w.assign((size_t) n * B, 0.0);
  s.assign((size_t) nkeep * nkeep * BB, 0.0);
  std::vector<double> y((size_t) n * BB, 0.0);
  std::vector<int> pattern(n), flag(n), filled(n, 0);
  double dk[BB];
  for (int k = 0; k < n; k++) {
    // (a kept row's L is solved with the eliminated rows, whose entries come first in each
    // column; the kept rows' entries would only update slots of y that are never read)
    if (k == ne) le = filled;
    const bool kept = k >= ne;
    int top = n;
    flag[k] = k;
    std::memset(dk, 0, sizeof(dk));
    for (int p = cp[k]; p < cp[k + 1]; p++) {
      int i = ri[p];
      const double *a = &vx[(size_t) p * BB];
      if (kept && i >= ne) {    // between kept blocks: the Schur complement's own term
        double *sab = &s[((size_t) (i - ne) * nkeep + (k - ne)) * BB];
        for (int e = 0; e < BB; e++) sab[e] += a[e];
        continue;
      }
      double *target = i == k ? dk : &y[(size_t) i * BB];
      for (int e = 0; e < BB; e++) target[e] += a[e];
      int len = 0;
      for (; i < ne && flag[i] != k; i = parent[i]) {
        pattern[len++] = i;
        flag[i] = k;
      }
      while (len > 0) pattern[--top] = pattern[--len];
    }
    for (; top < n; top++) {
      const int i = pattern[top];
      double yi[BB];
      double *yslot = &y[(size_t) i * BB];
      std::memcpy(yi, yslot, sizeof(yi));
      std::memset(yslot, 0, sizeof(yi));
      const int end = lp[i] + filled[i];
      const int solved = kept ? lp[i] + le[i] : end;
      for (int q = lp[i]; q < solved; q++)
        mul_sub(&lx[(size_t) q * BB], yi, &y[(size_t) li[q] * BB]);
      // W = l_i^-1 Y_i; L(k, i) = (l_i^-T W)^T; D_k -= W^T W (a Gram matrix: the update
      // keeps D_k symmetric positive definite to rounding, as scalar LDL^T does)
      double wi[BB];
      std::memcpy(wi, yi, sizeof(wi));
      lower_solve(&dl[(size_t) i * BB], wi, B);
      double xi[BB];
      std::memcpy(xi, wi, sizeof(xi));
      upper_solve(&dl[(size_t) i * BB], xi, B);
      double *lki = &lx[(size_t) end * BB];
      for (int r = 0; r < B; r++)
        for (int c = 0; c < B; c++) lki[r * B + c] = xi[c * B + r];
      double gram[BB];
      transpose_mul(wi, wi, gram);
      for (int e = 0; e < BB; e++) dk[e] -= gram[e];
      li[end] = k;
      filled[i]++;
    }
    if (kept) continue;
    // (D_k is symmetric up to rounding: its mean with its transpose is factorised)
    for (int r = 0; r < B; r++)
      for (int c = r + 1; c < B; c++)
        dk[r * B + c] = dk[c * B + r] = 0.5 * (dk[r * B + c] + dk[c * B + r]);
    if (!cholesky(dk, &dl[(size_t) k * BB])) {
      bad = perm[k];
      return false;
    }
  }
  if (nkeep == 0) le = filled;
  schur_update();
  return true;
}

/* ----------------------------------------------------------------------
   S = A_KK - sum over eliminated i of L(a, i) D_i L(b, i)^T for the kept
   rows a <= b of each column i (V = L(a, i) l_i, with D_i = l_i l_i^T)
------------------------------------------------------------------------- */

void Factor::schur_update()
{
  if (nkeep == 0) return;
  std::vector<double> v;
  for (int i = 0; i < ne; i++) {
    const int q0 = lp[i] + le[i], q1 = lp[i + 1];
    if (q0 == q1) continue;
    v.assign((size_t) (q1 - q0) * BB, 0.0);
    const double *l = &dl[(size_t) i * BB];
    for (int q = q0; q < q1; q++) {
      const double *lk = &lx[(size_t) q * BB];
      double *vq = &v[(size_t) (q - q0) * BB];
      for (int r = 0; r < B; r++)
        for (int c = 0; c < B; c++)
          for (int m = c; m < B; m++) vq[r * B + c] += lk[r * B + m] * l[m * B + c];
    }
    for (int q = q0; q < q1; q++) {
      const int a = li[q] - ne;
      const double *va = &v[(size_t) (q - q0) * BB];
      for (int t = q; t < q1; t++) {
        const double *vb = &v[(size_t) (t - q0) * BB];
        double *sab = &s[((size_t) a * nkeep + (li[t] - ne)) * BB];
        for (int r = 0; r < B; r++)
          for (int c = 0; c < B; c++)
            sab[r * B + c] -= va[r * B] * vb[c * B] + va[r * B + 1] * vb[c * B + 1] +
                va[r * B + 2] * vb[c * B + 2];
      }
    }
  }
}

/* ---------------------------------------------------------------------- */

void Factor::solve(const double *b, double *x) const
{
  forward(b, nullptr);
  backward(nullptr, x);
}

void Factor::forward(const double *b, double *c) const
{
  for (int k = 0; k < n; k++)
    for (int e = 0; e < B; e++) w[(size_t) k * B + e] = b[(size_t) perm[k] * B + e];
  // (the entries of w read or summed into are held in locals: w's rows may alias, so the
  // compiler would store and reload them at every block; measured, the back substitution so
  // written took 3 times the forward one)
  for (int j = 0; j < ne; j++) {
    const double w0 = w[(size_t) j * B], w1 = w[(size_t) j * B + 1], w2 = w[(size_t) j * B + 2];
    for (int q = lp[j]; q < lp[j + 1]; q++) {
      const double *l = &lx[(size_t) q * BB];
      double *wr = &w[(size_t) li[q] * B];
      for (int r = 0; r < B; r++) wr[r] -= l[r * B] * w0 + l[r * B + 1] * w1 + l[r * B + 2] * w2;
    }
  }
  for (int j = 0; j < ne; j++) {
    lower_solve(&dl[(size_t) j * BB], &w[(size_t) j * B], 1);
    upper_solve(&dl[(size_t) j * BB], &w[(size_t) j * B], 1);
  }
  if (c != nullptr) std::memcpy(c, &w[(size_t) ne * B], sizeof(double) * nkeep * B);
}

void Factor::backward(const double *xk, double *x) const
{
  if (xk != nullptr) std::memcpy(&w[(size_t) ne * B], xk, sizeof(double) * nkeep * B);
  for (int j = ne - 1; j >= 0; j--) {
    double acc[B] = {0.0, 0.0, 0.0};
    // (each column's blocks from its last: the columns go backwards, so the whole pass reads
    // L as one descending stream, which the hardware prefetches; read forwards within each
    // column it took 2.3 times the forward solve, measured at 8 000 discs)
    for (int q = lp[j + 1] - 1; q >= lp[j]; q--) {
      const double *l = &lx[(size_t) q * BB];
      const double *wr = &w[(size_t) li[q] * B];
      for (int c = 0; c < B; c++) acc[c] += l[c] * wr[0] + l[B + c] * wr[1] + l[2 * B + c] * wr[2];
    }
    for (int c = 0; c < B; c++) w[(size_t) j * B + c] -= acc[c];
  }
  for (int k = 0; k < n; k++)
    for (int e = 0; e < B; e++) x[(size_t) perm[k] * B + e] = w[(size_t) k * B + e];
}
