/* ----------------------------------------------------------------------
   sinternet: 'precond factor' of fix sinter/overdamped (see
   factor_preconditioner.h).

   This file is part of sinternet, distributed under the GNU General Public
   License version 2 or later (see LICENSE).
------------------------------------------------------------------------- */

#include "factor_preconditioner.h"

#include "atom.h"
#include "comm.h"
#include "domain.h"
#include "error.h"
#include "update.h"
#include "utils.h"

#include <algorithm>
#include <array>
#include <cmath>

using namespace LAMMPS_NS;

namespace {
// the gradients of one contact's normal and tangential relative velocity with respect to
// (v_i, omega_i, v_j, omega_j) in 2d (the product of sinter_law.h, written out)
void contact_gradients(const SinterLaw::Contact &c, double gn[6], double gt[6])
{
  const double n0 = c.n[0], n1 = c.n[1], t0 = -n1, t1 = n0;
  const double a[6] = {n0, n1, 0.0, -n0, -n1, 0.0};
  const double b[6] = {t0, t1, -c.li, -t0, -t1, -c.lj};
  std::copy(a, a + 6, gn);
  std::copy(b, b + 6, gt);
}
}    // namespace

/* ----------------------------------------------------------------------
   what precond factor needs of the run (checked in init)
------------------------------------------------------------------------- */

void FactorPreconditioner::check_setting()
{
  if (comm->nprocs > 1)
    error->all(FLERR,
               "Fix sinter/overdamped: precond factor runs on one MPI rank (it factorises the "
               "whole layer's matrix); use precond globalmass on {} ranks",
               comm->nprocs);
  if (domain->dimension != 2)
    error->all(FLERR,
               "Fix sinter/overdamped: precond factor is for 2d layers; use precond globalmass "
               "in 3d");
  if (domain->xperiodic || domain->yperiodic)
    error->all(FLERR,
               "Fix sinter/overdamped: precond factor needs non-periodic x and y boundaries "
               "(its matrix holds contacts between owned atoms only); use precond globalmass, "
               "or boundary f f p");
}

/* ----------------------------------------------------------------------
   a new factor if this one is no longer valid, and the CG pointed at its
   solve
------------------------------------------------------------------------- */

int FactorPreconditioner::prepare(SinterCG::Vectors &vec, const ViscousOperator &op,
                                  const Unknowns &unknowns, int groupbit, double inertia,
                                  int maxiter)
{
  if (!still_valid(vec, op)) factorize(vec, op, unknowns, groupbit, inertia);
  point_at_solve(vec);
  return std::min(maxiter, MAXITER);
}

void FactorPreconditioner::solved(int iter)
{
  last_iter = iter;
  if (fresh_iter < 0) fresh_iter = iter;
}

bool FactorPreconditioner::raise_shift()
{
  if (shift_in_use() * SHIFT_RAISE > MAX_SHIFT * (1.0 + 1.0e-12)) return false;
  raised *= SHIFT_RAISE;
  stale = true;
  return true;
}

/* ----------------------------------------------------------------------
   assemble C + beta M over every entry of the group's atoms (the entries
   that are not unknowns, a disc without a contact, decoupled: beta M
   only, and never read) and factorise it
------------------------------------------------------------------------- */

void FactorPreconditioner::factorize(const SinterCG::Vectors &vec, const ViscousOperator &op,
                                     const Unknowns &unknowns, int groupbit, double inertia)
{
  stale = false;
  fresh_iter = -1;
  factorisations++;
  keys = link_keys(op);
  live.assign(vec.n, 0);
  for (int o = 0; o < vec.n; o++) live[o] = vec.z[o] > 0.0 ? 1 : 0;
  const int nlocal = atom->nlocal, nd = unknowns.ndof;
  // one block per atom of the group (its v_x, v_y, omega_z: CG entries i nd + k)
  slot.assign(vec.n, -1);
  entries.clear();
  std::vector<int> atom_block(nlocal, -1);
  std::vector<double> mass;
  for (int i = 0; i < nlocal; i++) {
    if (!(atom->mask[i] & groupbit)) continue;
    atom_block[i] = (int) entries.size() / nd;
    const double mi[2] = {atom->rmass[i],
                          inertia * atom->rmass[i] * atom->radius[i] * atom->radius[i]};
    for (int k = 0; k < nd; k++) {
      slot[i * nd + k] = (int) entries.size();
      entries.push_back(i * nd + k);
      mass.push_back(mi[unknowns.dofs[k] / 3]);
    }
  }
  const int nb = (int) entries.size() / nd;
  rhs.assign(entries.size(), 0.0);
  // the blocks of C above the diagonal by block columns, its diagonal blocks, the adjacency
  constexpr int BB = SinterLDL::BB;
  std::vector<std::vector<std::pair<int, std::array<double, BB>>>> cols(nb);
  std::vector<double> diag((size_t) nb * BB, 0.0);
  std::vector<std::vector<int>> near(nlocal);
  for (const ViscousOperator::Link &l : op.links()) {
    if (!l.jlocal)
      error->all(FLERR,
                 "Fix sinter/overdamped: precond factor needs every contact between owned "
                 "atoms (no periodic boundaries); use precond globalmass");
    double gn[6], gt[6];
    contact_gradients(l.c, gn, gt);
    const int bi = atom_block[l.i], bj = atom_block[l.j];
    // block (p, q) of the link: rows of atom p (offset 3 a), columns of atom q (offset 3 c)
    const auto block = [&](int ao, int co, double *out, bool add) {
      for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++) {
          const double v = l.c.cn * gn[ao + r] * gn[co + c] + l.c.ct * gt[ao + r] * gt[co + c];
          out[r * 3 + c] = add ? out[r * 3 + c] + v : v;
        }
    };
    if (bi >= 0) block(0, 0, &diag[(size_t) bi * BB], true);
    if (bj >= 0) block(3, 3, &diag[(size_t) bj * BB], true);
    if (bi >= 0 && bj >= 0 && bi != bj) {
      std::array<double, BB> off;
      if (bi < bj)
        block(0, 3, off.data(), false);
      else
        block(3, 0, off.data(), false);
      cols[std::max(bi, bj)].push_back({std::min(bi, bj), off});
    }
    near[l.i].push_back(l.j);
    near[l.j].push_back(l.i);
  }
  // beta = shift times the largest C_kk / M_kk (within a small factor of lambda_max(M^-1 C))
  double ratio = 0.0;
  for (int b = 0; b < nb; b++)
    for (int k = 0; k < nd; k++)
      ratio = std::max(ratio, diag[(size_t) b * BB + k * 4] / mass[(size_t) b * nd + k]);
  const double beta = shift_in_use() * (ratio > 0.0 ? ratio : 1.0);
  std::vector<int> col_ptr(nb + 1, 0), row;
  std::vector<double> value;
  for (int b = 0; b < nb; b++) {
    for (int k = 0; k < nd; k++) diag[(size_t) b * BB + k * 4] += beta * mass[(size_t) b * nd + k];
    row.push_back(b);
    value.insert(value.end(), &diag[(size_t) b * BB], &diag[(size_t) b * BB] + BB);
    for (const auto &e : cols[b]) {
      row.push_back(e.first);
      value.insert(value.end(), e.second.begin(), e.second.end());
    }
    col_ptr[b + 1] = (int) row.size();
  }
  const bool ok = ldl.factorize(nb, col_ptr, row, value, order(near, nd));
  if (!ok)
    error->all(FLERR,
               "Fix sinter/overdamped: precond factor: the block of atom {} in the factor of C + "
               "beta M is not positive definite at step {} (shift {:g}); raise shift, or use "
               "precond globalmass",
               atom->tag[entries[(size_t) ldl.failed_block() * nd] / nd], update->ntimestep,
               shift_in_use());
}

/* ----------------------------------------------------------------------
   the order of elimination: the particles by nested dissection of their
   positions and contacts, each with its entries
------------------------------------------------------------------------- */

std::vector<int> FactorPreconditioner::order(const std::vector<std::vector<int>> &near,
                                             int nd) const
{
  const int nlocal = atom->nlocal;
  std::vector<double> px(nlocal), py(nlocal);
  std::vector<int> adj_ptr(nlocal + 1, 0), adj;
  for (int i = 0; i < nlocal; i++) {
    px[i] = atom->x[i][0];
    py[i] = atom->x[i][1];
    adj_ptr[i + 1] = adj_ptr[i] + (int) near[i].size();
    adj.insert(adj.end(), near[i].begin(), near[i].end());
  }
  std::vector<int> order;
  order.reserve(entries.size() / nd);
  for (int i : SinterLDL::nested_dissection(px, py, adj_ptr, adj))
    if (slot[i * nd] >= 0) order.push_back(slot[i * nd] / nd);
  return order;
}

/* ----------------------------------------------------------------------
   the links as sorted keys: the pair of local indices and which of c_n, c_t
   is positive (the mechanisms of C depend on these and on the positions only)
------------------------------------------------------------------------- */

std::vector<long long> FactorPreconditioner::link_keys(const ViscousOperator &op) const
{
  const long long stride = atom->nlocal + atom->nghost;
  std::vector<long long> keys;
  keys.reserve(op.links().size());
  for (const ViscousOperator::Link &l : op.links()) {
    const int flags = (l.c.cn > 0.0 ? 1 : 0) + (l.c.ct > 0.0 ? 2 : 0);
    if (flags == 0) continue;
    const long long lo = std::min(l.i, l.j), hi = std::max(l.i, l.j);
    keys.push_back((lo * stride + hi) * 4 + flags);
  }
  std::sort(keys.begin(), keys.end());
  return keys;
}

/* ----------------------------------------------------------------------
   whether the factor may precondition this solve too.  A Newton pass of the
   young contacts changes coefficients, not positions or links: the
   mechanisms of C (which depend on the links, on which of their c_n, c_t are
   positive and on the positions only) stay those of the factor, and P M n =
   n / beta holds exactly.  Any other change needs a new factor: new
   positions (a new step), a link lost or gained (a closing gap), a new set
   of unknowns.  A factor that merely lacks a new link would keep the limit
   too, but it sees a disc joined by that link as free (beta M only) and
   amplifies its residual by 1 / beta; measured on 8 000 discs, the rounding
   of the velocities so amplified then leaves net forces of 1e-4 of the
   sintering forces.  A factor whose coefficients drifted (the solve took
   more than REFRESH_RATIO times the iterations of its first plus
   REFRESH_SLACK) is renewed too.
------------------------------------------------------------------------- */

bool FactorPreconditioner::still_valid(const SinterCG::Vectors &vec,
                                       const ViscousOperator &op) const
{
  if (stale || entries.empty()) return false;
  if (fresh_iter >= 0 && last_iter > REFRESH_RATIO * fresh_iter + REFRESH_SLACK) return false;
  if ((int) live.size() != vec.n) return false;
  for (int o = 0; o < vec.n; o++)
    if ((vec.z[o] > 0.0) != (live[o] != 0)) return false;
  return link_keys(op) == keys;
}

/* ----------------------------------------------------------------------
   the CG's preconditioner: the factor's solve on the live entries, 0 on
   the others
------------------------------------------------------------------------- */

void FactorPreconditioner::point_at_solve(SinterCG::Vectors &vec)
{
  const int n = (int) entries.size();
  const int total = vec.n;
  const double *z = vec.z;
  vec.apply_pc = [this, n, total, z](const double *in, double *out) {
    for (int k = 0; k < n; k++) {
      const int o = entries[k];
      rhs[k] = z[o] > 0.0 ? in[o] : 0.0;
    }
    std::fill(out, out + total, 0.0);
    ldl.solve(rhs.data(), rhs.data());
    for (int k = 0; k < n; k++) {
      const int o = entries[k];
      if (z[o] > 0.0) out[o] = rhs[k];
    }
  };
}
