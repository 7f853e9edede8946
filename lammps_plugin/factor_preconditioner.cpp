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
#include "force.h"
#include "update.h"
#include "utils.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <unordered_map>

using namespace LAMMPS_NS;

namespace {
constexpr int BB = SinterLDL::BB;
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

// factorise the matrix of nb blocks given as blocks (p[k], q[k]: rows of p, columns of q;
// duplicates summed), the blocks in kept last (kept, in that order), the others ordered by
// nested dissection of their centres (x, y) and links; false if a block is not positive
// definite
bool factor_blocks(SinterLDL::Factor &f, int nb, const std::vector<int> &p,
                   const std::vector<int> &q, const std::vector<std::array<double, BB>> &v,
                   const std::vector<double> &x, const std::vector<double> &y,
                   const std::vector<int> &kept)
{
  // the upper triangle by block columns (a block below the diagonal, transposed)
  std::vector<int> col_ptr(nb + 1, 0);
  for (size_t k = 0; k < p.size(); k++) col_ptr[std::max(p[k], q[k]) + 1]++;
  for (int b = 0; b < nb; b++) col_ptr[b + 1] += col_ptr[b];
  std::vector<int> next(col_ptr.begin(), col_ptr.end() - 1), row(p.size());
  std::vector<double> value(p.size() * BB);
  // the eliminated blocks, numbered 0.. for the dissection, and their links
  std::vector<int> sub(nb, 0), of;
  for (int b : kept) sub[b] = -1;
  for (int b = 0; b < nb; b++)
    if (sub[b] == 0) {
      sub[b] = (int) of.size();
      of.push_back(b);
    }
  std::vector<std::vector<int>> near(of.size());
  for (size_t k = 0; k < p.size(); k++) {
    const int a = std::min(p[k], q[k]), c = std::max(p[k], q[k]);
    const int at = next[c]++;
    row[at] = a;
    for (int r = 0; r < 3; r++)
      for (int s = 0; s < 3; s++)
        value[(size_t) at * BB + r * 3 + s] = p[k] <= q[k] ? v[k][r * 3 + s] : v[k][s * 3 + r];
    if (a != c && sub[a] >= 0 && sub[c] >= 0) {
      near[sub[a]].push_back(sub[c]);
      near[sub[c]].push_back(sub[a]);
    }
  }
  const int ne = (int) of.size();
  std::vector<double> sx(ne), sy(ne);
  std::vector<int> adj_ptr(ne + 1, 0), adj;
  for (int e = 0; e < ne; e++) {
    sx[e] = x[of[e]];
    sy[e] = y[of[e]];
    adj_ptr[e + 1] = adj_ptr[e] + (int) near[e].size();
    adj.insert(adj.end(), near[e].begin(), near[e].end());
  }
  std::vector<int> order;
  order.reserve(nb);
  for (int e : SinterLDL::nested_dissection(sx, sy, adj_ptr, adj)) order.push_back(of[e]);
  order.insert(order.end(), kept.begin(), kept.end());
  return f.factorize(nb, col_ptr, row, value, order, (int) kept.size());
}
}    // namespace

/* ----------------------------------------------------------------------
   what precond factor needs of the run (checked in init)
------------------------------------------------------------------------- */

void FactorPreconditioner::check_setting()
{
  if (domain->dimension != 2)
    error->all(FLERR,
               "Fix sinter/overdamped: precond factor is for 2d layers; use precond globalmass "
               "in 3d");
  if (!atom->tag_enable)
    error->all(FLERR,
               "Fix sinter/overdamped: precond factor needs atom IDs (its matrix is keyed by "
               "them): drop 'atom_modify id no', or use precond globalmass");
}

/* ----------------------------------------------------------------------
   a new factor if this one is no longer valid, and the CG pointed at its
   solve
------------------------------------------------------------------------- */

int FactorPreconditioner::prepare(SinterCG::Vectors &vec, const ViscousOperator &op,
                                  const Unknowns &unknowns, int groupbit, double inertia,
                                  int maxiter)
{
  if (still_valid(vec, op)) {
    added.clear();
    added_pairs.clear();
  } else if (update_for_added_links(vec, op, unknowns, groupbit)) {
    updated++;
  } else {
    factorize(vec, op, unknowns, groupbit, inertia);
  }
  point_at_solve(vec);
  return std::min(maxiter, MAXITER);
}

void FactorPreconditioner::solved(int iter)
{
  last_iter = iter;
  if (fresh_iter < 0) fresh_iter = iter;
}

void ShiftHold::new_step()
{
  if (raised > 1.0) {
    if (served++ < hold) return;
    raised = 1.0;
    served = 0;
    back = true;
  } else if (back) {
    back = false;
    hold = 0;
  }
}

void ShiftHold::raise(double factor)
{
  if (back) hold = std::max<bigint>(1, 2 * hold);
  back = false;
  served = 0;
  raised *= factor;
}

void FactorPreconditioner::new_positions()
{
  stale = true;
  held.new_step();
}

bool FactorPreconditioner::raise_shift()
{
  if (shift_in_use() * SHIFT_RAISE > MAX_SHIFT * (1.0 + 1.0e-12)) return false;
  held.raise(SHIFT_RAISE);
  stale = true;
  return true;
}

/* ----------------------------------------------------------------------
   the largest C_kk / M_kk of this rank's group entries (the ranks' largest
   is summed up only when a factorisation needs it)
------------------------------------------------------------------------- */

void FactorPreconditioner::note_diagonal(double *const *diag, const Unknowns &unknowns,
                                         int groupbit, double inertia)
{
  double mine = 0.0;
  for (int i = 0; i < atom->nlocal; i++) {
    if (!(atom->mask[i] & groupbit)) continue;
    const double mi[2] = {atom->rmass[i],
                          inertia * atom->rmass[i] * atom->radius[i] * atom->radius[i]};
    for (int k = 0; k < unknowns.ndof; k++) {
      const int d = unknowns.dofs[k];
      mine = std::max(mine, diag[i][d] / mi[d / 3]);
    }
  }
  local_ratio = mine;
}

/* ----------------------------------------------------------------------
   factorise C + beta M over every entry of the group's atoms (the entries
   that are not unknowns, a disc without a contact, decoupled: beta M only,
   and never read): each rank its part but for its interface, rank 0 the
   interface's Schur complement summed over the ranks
------------------------------------------------------------------------- */

void FactorPreconditioner::factorize(const SinterCG::Vectors &vec, const ViscousOperator &op,
                                     const Unknowns &unknowns, int groupbit, double inertia)
{
  stale = false;
  factored = true;
  fresh_iter = -1;
  factorisations++;
  added.clear();
  added_pairs.clear();
  keys = link_keys(op);
  live.assign(vec.n, 0);
  for (int o = 0; o < vec.n; o++) live[o] = vec.z[o] > 0.0 ? 1 : 0;
  // beta = shift times the largest C_kk / M_kk (within a small factor of lambda_max(M^-1 C))
  double ratio = 0.0;
  MPI_Allreduce(&local_ratio, &ratio, 1, MPI_DOUBLE, MPI_MAX, world);
  const double beta = shift_in_use() * (ratio > 0.0 ? ratio : 1.0);
  const Part mine = part(op, unknowns, groupbit, inertia, beta);
  rhs.assign((size_t) mine.nb * SinterLDL::B, 0.0);
  kept_rhs.assign(mine.kept.size() * SinterLDL::B, 0.0);
  // (each rank's Schur complement is dense over its interface)
  const double schur_bytes = 8.0 * SinterLDL::BB * (double) mine.kept.size() * mine.kept.size();
  if (schur_bytes > MAX_SCHUR_BYTES)
    error->one(FLERR,
               "Fix sinter/overdamped: precond factor: {} atoms of rank {} touch other ranks' "
               "atoms; the Schur complement of that interface would take {:.3g} GB: use fewer "
               "MPI ranks (or a processors grid with fewer cuts through the layer), or precond "
               "globalmass",
               mine.kept.size(), comm->me, schur_bytes * 1.0e-9);
  tagint failed = 0;
  if (!factor_blocks(own, mine.nb, mine.p, mine.q, mine.v, mine.x, mine.y, mine.kept))
    failed = atom->tag[entries[(size_t) own.failed_block() * SinterLDL::B] / SinterLDL::B];
  const bigint nkept = (bigint) mine.kept.size();
  MPI_Allreduce(&nkept, &interface_atoms, 1, MPI_LMP_BIGINT, MPI_SUM, world);
  if (interface_atoms > 0) {
    FactorGather::Share all;
    std::vector<int> p, q;
    whole.collect(interface_share(mine), all, p, q);
    if (comm->me == 0) {
      const int ni = (int) all.tag.size();
      for (size_t k = 0; k < all.block.size(); k++) {
        if (p[k] < 0 || q[k] < 0)
          error->one(FLERR,
                     "Fix sinter/overdamped: precond factor: a link to atom {} reached rank 0, "
                     "but no rank keeps that atom in the interface; please report this",
                     all.block_pq[2 * k + (p[k] < 0 ? 0 : 1)]);
      }
      joint_rhs.assign((size_t) ni * SinterLDL::B, 0.0);
      if (!factor_blocks(joint, ni, p, q, all.block, all.x, all.y, {}))
        failed = all.tag[joint.failed_block()];
    }
  }
  tagint any = 0;
  MPI_Allreduce(&failed, &any, 1, MPI_LMP_TAGINT, MPI_MAX, world);
  if (any != 0)
    error->all(FLERR,
               "Fix sinter/overdamped: precond factor: the block of atom {} in the factor of C + "
               "beta M is not positive definite at step {} (shift {:g}); raise shift, or use "
               "precond globalmass",
               any, update->ntimestep, shift_in_use());
}

/* ----------------------------------------------------------------------
   this rank's group atoms and its blocks of C + beta M: a link adds to the
   rows of atom i and, with newton on or an owned j, to those of j (as the
   operator sums it), and the block above the diagonal (rows of the smaller
   ID) comes from the rank that owns those rows.  A link to a periodic image
   of an owned atom is a link to that atom; a link to another rank's atom
   makes both its atoms interface atoms, and its blocks go to rank 0
------------------------------------------------------------------------- */

FactorPreconditioner::Part FactorPreconditioner::part(const ViscousOperator &op,
                                                      const Unknowns &unknowns, int groupbit,
                                                      double inertia, double beta)
{
  constexpr int BB = SinterLDL::BB;
  const int nlocal = atom->nlocal, nd = unknowns.ndof;
  const int *mask = atom->mask;
  const tagint *tag = atom->tag;
  Part mine;
  entries.clear();
  std::unordered_map<tagint, int> block_of;
  for (int i = 0; i < nlocal; i++) {
    if (!(mask[i] & groupbit)) continue;
    const double mi[2] = {atom->rmass[i],
                          inertia * atom->rmass[i] * atom->radius[i] * atom->radius[i]};
    std::array<double, BB> bm{};
    for (int k = 0; k < nd; k++) {
      entries.push_back(i * nd + k);
      bm[k * 4] = beta * mi[unknowns.dofs[k] / 3];
    }
    block_of[tag[i]] = mine.nb;
    mine.p.push_back(mine.nb);
    mine.q.push_back(mine.nb);
    mine.v.push_back(bm);
    mine.x.push_back(atom->x[i][0]);
    mine.y.push_back(atom->x[i][1]);
    mine.nb++;
  }
  const bool newton = force->newton_pair != 0;
  std::vector<char> interface(mine.nb, 0);
  // (1 on a ghost of another rank's atom that a link of this rank touches; summed to its owner)
  std::vector<double> touched((size_t) nlocal + atom->nghost, 0.0);
  for (const ViscousOperator::Link &l : op.links()) {
    const bool in_i = mask[l.i] & groupbit, in_j = mask[l.j] & groupbit;
    if (!in_i && !in_j) continue;
    if (!in_i || !in_j) {    // (a link to an atom outside the group: a diagonal block only)
      if (in_i) {
        const int bi = block_of.at(tag[l.i]);
        add_link_block(l, 0, 0, bi, bi, mine);
      } else if (newton || l.jlocal) {
        const auto found = block_of.find(tag[l.j]);
        const int bj = found == block_of.end() ? -1 : found->second;
        add_link_block(l, 3, 3, bj, bj, mine);
        if (bj < 0) touched[l.j] = 1.0;    // (its owner keeps it: rank 0 sums it)
      }
      continue;
    }
    if (tag[l.i] == tag[l.j])
      error->one(FLERR,
                 "Fix sinter/overdamped: precond factor: atom {} touches its own periodic "
                 "image; make the periodic box wider than two diameters",
                 tag[l.i]);
    const int bi = block_of.at(tag[l.i]);
    const auto found = block_of.find(tag[l.j]);
    const int bj = found == block_of.end() ? -1 : found->second;
    const bool rows_j = newton || l.jlocal;
    const bool upper_i = tag[l.i] < tag[l.j];
    add_link_block(l, 0, 0, bi, bi, mine);
    if (bj >= 0) {
      if (rows_j) add_link_block(l, 3, 3, bj, bj, mine);
      if (upper_i)
        add_link_block(l, 0, 3, bi, bj, mine);
      else if (rows_j)
        add_link_block(l, 3, 0, bj, bi, mine);
      continue;
    }
    // another rank's atom: both are interface atoms, the link's other blocks are rank 0's
    interface[bi] = 1;
    touched[l.j] = 1.0;
    if (rows_j) add_link_block(l, 3, 3, -1, -1, mine);
    if (upper_i)
      add_link_block(l, 0, 3, -1, -1, mine);
    else if (rows_j)
      add_link_block(l, 3, 0, -1, -1, mine);
  }
  // (the owner of an atom that another rank's link touches is told by the reverse
  // communication of the ghosts: with newton on it may not hold that link itself)
  sum_to_owners(touched.data());
  for (int i = 0; i < nlocal; i++)
    if (touched[i] > 0.0 && (mask[i] & groupbit)) interface[block_of.at(tag[i])] = 1;
  for (int b = 0; b < mine.nb; b++)
    if (interface[b]) mine.kept.push_back(b);
  return mine;
}

/* ----------------------------------------------------------------------
   block (rows of atom ao, columns of atom co: 0 for i, 3 for j) of link l,
   between blocks bp and bq of this rank's part, or (bp < 0) by atom ID for
   rank 0
------------------------------------------------------------------------- */

void FactorPreconditioner::add_link_block(const ViscousOperator::Link &l, int ao, int co, int bp,
                                          int bq, Part &mine) const
{
  double gn[6], gt[6];
  contact_gradients(l.c, gn, gt);
  std::array<double, SinterLDL::BB> v;
  for (int r = 0; r < 3; r++)
    for (int c = 0; c < 3; c++)
      v[r * 3 + c] = l.c.cn * gn[ao + r] * gn[co + c] + l.c.ct * gt[ao + r] * gt[co + c];
  if (bp >= 0 && bq >= 0) {
    mine.p.push_back(bp);
    mine.q.push_back(bq);
    mine.v.push_back(v);
    return;
  }
  mine.cross.block_pq.push_back(atom->tag[ao ? l.j : l.i]);
  mine.cross.block_pq.push_back(atom->tag[co ? l.j : l.i]);
  mine.cross.block.push_back(v);
}

/* ----------------------------------------------------------------------
   this rank's interface atoms, its blocks of their Schur complement (those
   that are not zero) and its blocks of the links to other ranks' atoms
------------------------------------------------------------------------- */

FactorGather::Share FactorPreconditioner::interface_share(const Part &mine) const
{
  constexpr int B = SinterLDL::B, BB = SinterLDL::BB;
  FactorGather::Share out = mine.cross;
  const int nk = (int) mine.kept.size();
  std::vector<tagint> id(nk);
  for (int a = 0; a < nk; a++) {
    const int b = mine.kept[a];
    id[a] = atom->tag[entries[(size_t) b * B] / B];
    out.tag.push_back(id[a]);
    out.x.push_back(mine.x[b]);
    out.y.push_back(mine.y[b]);
  }
  const std::vector<double> &s = own.schur();
  for (int a = 0; a < nk; a++)
    for (int b = a; b < nk; b++) {
      const double *sab = &s[((size_t) a * nk + b) * BB];
      std::array<double, BB> v;
      bool zero = true;
      for (int e = 0; e < BB; e++) {
        v[e] = sab[e];
        zero = zero && v[e] == 0.0;
      }
      if (zero) continue;
      out.block_pq.push_back(id[a]);
      out.block_pq.push_back(id[b]);
      out.block.push_back(v);
    }
  return out;
}
/* ----------------------------------------------------------------------
   the links as sorted keys: the pair of local indices and which of c_n, c_t
   is positive (the mechanisms of C depend on these and on the positions only)
------------------------------------------------------------------------- */

long long FactorPreconditioner::link_key(const ViscousOperator::Link &l) const
{
  const int flags = (l.c.cn > 0.0 ? 1 : 0) + (l.c.ct > 0.0 ? 2 : 0);
  if (flags == 0) return -1;
  const long long stride = atom->nlocal + atom->nghost;
  const long long lo = std::min(l.i, l.j), hi = std::max(l.i, l.j);
  return (lo * stride + hi) * 4 + flags;
}

std::vector<long long> FactorPreconditioner::link_keys(const ViscousOperator &op) const
{
  std::vector<long long> keys;
  keys.reserve(op.links().size());
  for (const ViscousOperator::Link &l : op.links()) {
    const long long key = link_key(l);
    if (key >= 0) keys.push_back(key);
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

bool FactorPreconditioner::same_entries(const SinterCG::Vectors &vec) const
{
  if ((int) live.size() != vec.n) return false;
  for (int o = 0; o < vec.n; o++)
    if ((vec.z[o] > 0.0) != (live[o] != 0)) return false;
  return true;
}

bool FactorPreconditioner::still_valid(const SinterCG::Vectors &vec,
                                       const ViscousOperator &op) const
{
  if (stale || !factored || drifted()) return false;
  // (every rank's links and unknowns unchanged)
  int same = same_entries(vec) ? 1 : 0;
  if (same && link_keys(op) != keys) same = 0;
  int all_same = 0;
  MPI_Allreduce(&same, &all_same, 1, MPI_INT, MPI_MIN, world);
  return all_same != 0;
}

/* ----------------------------------------------------------------------
   the CG's preconditioner: the factor's solve on the live entries (on
   rank 0, for every rank's), 0 on the others
------------------------------------------------------------------------- */

void FactorPreconditioner::point_at_solve(SinterCG::Vectors &vec)
{
  const int total = vec.n;
  const double *z = vec.z;
  vec.apply_pc = [this, total, z](const double *in, double *out) {
    solve_entries(z, total, in, out);
    added.correct(out);
  };
}

void FactorPreconditioner::solve_entries(const double *z, int total, const double *in, double *out)
{
  const int n = (int) entries.size();
  for (int k = 0; k < n; k++) {
    const int o = entries[k];
    rhs[k] = z[o] > 0.0 ? in[o] : 0.0;
  }
  std::fill(out, out + total, 0.0);
  if (interface_atoms == 0) {
    own.solve(rhs.data(), rhs.data());
  } else {
    own.forward(rhs.data(), kept_rhs.data());
    whole.gather(kept_rhs.data(), joint_rhs.data());
    if (comm->me == 0) joint.solve(joint_rhs.data(), joint_rhs.data());
    whole.scatter(joint_rhs.data(), kept_rhs.data());
    own.backward(kept_rhs.data(), rhs.data());
  }
  for (int k = 0; k < n; k++) {
    const int o = entries[k];
    if (z[o] > 0.0) out[o] = rhs[k];
  }
}
