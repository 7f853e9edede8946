/* ----------------------------------------------------------------------
   sinternet: precond factor for links added within a step (gaps implicit:
   a gap found to close inside it).  Whether the step's factor still serves,
   with the Woodbury update for those links (factor_link_update.h), and the
   update's columns, on any number of ranks: each rank finds its added
   links, the ranks share them (atom IDs, c_n, normal) in one order, and each
   rank gives the update its own atoms' entries.  Member functions of
   FactorPreconditioner (factor_preconditioner.h).

   This file is part of sinternet, distributed under the GNU General Public
   License version 2 or later (see LICENSE).
------------------------------------------------------------------------- */

#include "factor_preconditioner.h"

#include "atom.h"
#include "comm.h"

#include <algorithm>
#include <utility>

using namespace LAMMPS_NS;

namespace {
// one added link as the ranks share it: the IDs of its atoms i and j, its c_n, its normal n
// (from i to j, 2d): the column is n on i's translations and -n on j's
constexpr int PACK = 5;

bool all_ranks(bool mine, MPI_Comm world)
{
  int me = mine ? 1 : 0, all = 0;
  MPI_Allreduce(&me, &all, 1, MPI_INT, MPI_MIN, world);
  return all != 0;
}

/* every rank's added links, in the order of the ranks and of their links, each pair once (a
   link between two ranks' atoms is on both with newton off: the first rank's is kept) */

std::vector<double> share_added_links(const std::vector<double> &mine, int nprocs, MPI_Comm world)
{
  std::vector<double> all = mine;
  if (nprocs > 1) {
    const int count = (int) mine.size();
    std::vector<int> counts(nprocs), offsets(nprocs, 0);
    MPI_Allgather(&count, 1, MPI_INT, counts.data(), 1, MPI_INT, world);
    for (int r = 1; r < nprocs; r++) offsets[r] = offsets[r - 1] + counts[r - 1];
    all.assign((size_t) offsets[nprocs - 1] + counts[nprocs - 1], 0.0);
    MPI_Allgatherv(mine.data(), count, MPI_DOUBLE, all.data(), counts.data(), offsets.data(),
                   MPI_DOUBLE, world);
  }
  std::vector<double> shared;
  std::vector<std::pair<double, double>> seen;
  for (size_t at = 0; at + PACK <= all.size(); at += PACK) {
    const std::pair<double, double> pair = {std::min(all[at], all[at + 1]),
                                            std::max(all[at], all[at + 1])};
    if (std::find(seen.begin(), seen.end(), pair) != seen.end()) continue;
    seen.push_back(pair);
    shared.insert(shared.end(), all.begin() + at, all.begin() + at + PACK);
  }
  return shared;
}

/* the atoms whose entries joined the unknowns since the factorisation (live: the factor's)
   are all atoms of the added links */

bool joined_atoms_linked(const SinterCG::Vectors &vec, const std::vector<char> &live,
                         const tagint *tag, int nd,
                         const std::vector<std::pair<tagint, tagint>> &pairs)
{
  for (int o = 0; o < vec.n; o++) {
    if (live[o] || !(vec.z[o] > 0.0)) continue;
    const tagint t = tag[o / nd];
    bool found = false;
    for (const auto &p : pairs) found = found || p.first == t || p.second == t;
    if (!found) return false;
  }
  return true;
}
}    // namespace

/* ----------------------------------------------------------------------
   the factor's entries and shift unchanged, and the links now those of the
   factor plus gaps linked since (c_n only): the factor serves with the
   Woodbury update for those links, its capacitance matrix refreshed with
   their c_n of this solve.  Collective; the same answer on every rank.
------------------------------------------------------------------------- */

bool FactorPreconditioner::update_for_added_links(const SinterCG::Vectors &vec,
                                                  const ViscousOperator &op,
                                                  const Unknowns &unknowns, int groupbit)
{
  if (stale || !factored || drifted()) return false;    // (the same on every rank)
  std::vector<double> mine;
  if (!all_ranks(local_added_links(vec, op, mine), world)) return false;
  const std::vector<double> shared = share_added_links(mine, comm->nprocs, world);
  const int k = (int) shared.size() / PACK;
  if (k == 0 || k > FactorLinkUpdate::MAX_LINKS) return false;
  std::vector<std::pair<tagint, tagint>> pairs(k);
  for (int q = 0; q < k; q++)
    pairs[q] = {(tagint) shared[(size_t) q * PACK], (tagint) shared[(size_t) q * PACK + 1]};
  // (a new entry is of an atom without a link in the factor, whose block there is beta M
  // alone, decoupled: it must be an atom of an added link)
  if (!all_ranks(joined_atoms_linked(vec, live, atom->tag, unknowns.ndof, pairs), world))
    return false;
  if (pairs != added_pairs) {
    const double *z = vec.z;
    const int total = vec.n;
    added.set(
        added_columns(shared, vec, unknowns, groupbit),
        [this, z, total](const double *in, double *out) { solve_entries(z, total, in, out); },
        total,
        [this](const double *local, double *global, int n) {
          MPI_Allreduce(local, global, n, MPI_DOUBLE, MPI_SUM, world);
        });
    added_pairs = pairs;
  }
  std::vector<double> cn(k);
  for (int q = 0; q < k; q++) cn[q] = shared[(size_t) q * PACK + 2];
  if (all_ranks(added.set_coefficients(cn), world)) return true;
  added.clear();
  added_pairs.clear();
  return false;
}

/* this rank's part: no entry lost, every link of the factor still there, and the others
   gaps with c_n only (packed in mine) */

bool FactorPreconditioner::local_added_links(const SinterCG::Vectors &vec,
                                             const ViscousOperator &op,
                                             std::vector<double> &mine) const
{
  if ((int) live.size() != vec.n) return false;
  for (int o = 0; o < vec.n; o++)
    if (live[o] && !(vec.z[o] > 0.0)) return false;
  const tagint *tag = atom->tag;
  size_t matched = 0;
  for (const ViscousOperator::Link &l : op.links()) {
    const long long key = link_key(l);
    if (key < 0) continue;
    if (std::binary_search(keys.begin(), keys.end(), key)) {
      matched++;
      continue;
    }
    if (l.c.ct > 0.0 || l.gap < 0) return false;
    if ((int) mine.size() >= PACK * FactorLinkUpdate::MAX_LINKS) return false;
    const double packed[PACK] = {(double) tag[l.i], (double) tag[l.j], l.c.cn, l.c.n[0], l.c.n[1]};
    mine.insert(mine.end(), packed, packed + PACK);
  }
  return matched == keys.size();
}

/* the columns of U on this rank's entries: the added links' normals on the translations of
   their atoms that this rank owns (an image's entries are its owner's) */

std::vector<FactorLinkUpdate::Column>
FactorPreconditioner::added_columns(const std::vector<double> &shared, const SinterCG::Vectors &vec,
                                    const Unknowns &unknowns, int groupbit) const
{
  const int k = (int) shared.size() / PACK, nd = unknowns.ndof;
  // this rank's owned atoms with the links' IDs
  std::vector<std::pair<tagint, int>> owned;
  for (int q = 0; q < k; q++)
    for (int side = 0; side < 2; side++)
      owned.emplace_back((tagint) shared[(size_t) q * PACK + side], -1);
  std::sort(owned.begin(), owned.end());
  owned.erase(std::unique(owned.begin(), owned.end()), owned.end());
  for (int i = 0; i < atom->nlocal; i++) {
    if (!(atom->mask[i] & groupbit)) continue;
    auto at = std::lower_bound(owned.begin(), owned.end(), std::make_pair(atom->tag[i], -1));
    if (at != owned.end() && at->first == atom->tag[i]) at->second = i;
  }
  std::vector<FactorLinkUpdate::Column> columns(k);
  for (int q = 0; q < k; q++) {
    const double *link = &shared[(size_t) q * PACK];
    FactorLinkUpdate::Column &c = columns[q];
    for (int side = 0; side < 2; side++) {
      const auto at =
          std::lower_bound(owned.begin(), owned.end(), std::make_pair((tagint) link[side], -1));
      const int a = at->second;
      if (a < 0) continue;
      for (int e = 0; e < nd; e++) {
        const int d = unknowns.dofs[e];
        if (d >= 2 || !(vec.z[a * nd + e] > 0.0)) continue;
        c.entry[c.n] = a * nd + e;
        c.value[c.n++] = side == 0 ? link[3 + d] : -link[3 + d];
      }
    }
  }
  return columns;
}
