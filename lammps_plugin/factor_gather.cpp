/* ----------------------------------------------------------------------
   sinternet: the interface matrix of 'precond factor' on MPI rank 0 (see
   factor_gather.h).

   This file is part of sinternet, distributed under the GNU General Public
   License version 2 or later (see LICENSE).
------------------------------------------------------------------------- */

#include "factor_gather.h"

#include "comm.h"
#include "error.h"

#include <algorithm>
#include <numeric>

using namespace LAMMPS_NS;
using SinterLDL::B;
using SinterLDL::BB;

namespace {
// rank 0: every rank's n items (each of per values of type: T holds per values), in rank
// order; n_of[r] gets the items of rank r.  Other ranks: nothing
template <typename T>
std::vector<T> gather_items(MPI_Comm world, int me, int nprocs, const T *mine, int n, int per,
                            MPI_Datatype type, std::vector<int> &n_of)
{
  n_of.assign(nprocs, 0);
  MPI_Gather(&n, 1, MPI_INT, n_of.data(), 1, MPI_INT, 0, world);
  std::vector<int> counts(nprocs, 0), displs(nprocs, 0);
  long long total = 0;
  for (int r = 0; r < nprocs; r++) {
    counts[r] = n_of[r] * per;
    displs[r] = (int) total;
    total += counts[r];
  }
  std::vector<T> all(me == 0 ? (size_t) total / per : 0);
  MPI_Gatherv(mine, n * per, type, all.data(), counts.data(), displs.data(), type, 0, world);
  return all;
}
}    // namespace

/* ----------------------------------------------------------------------
   every rank's share on rank 0, its atoms in ID order
------------------------------------------------------------------------- */

void FactorGather::collect(const Share &mine, Share &whole, std::vector<int> &p,
                           std::vector<int> &q)
{
  const int me = comm->me, nprocs = comm->nprocs;
  const int na = (int) mine.tag.size(), nblocks = (int) mine.block.size();
  nlocal_entries = na * B;
  std::vector<int> atoms_of, unused;
  const std::vector<tagint> tags =
      gather_items(world, me, nprocs, mine.tag.data(), na, 1, MPI_LMP_TAGINT, atoms_of);
  const std::vector<double> x =
      gather_items(world, me, nprocs, mine.x.data(), na, 1, MPI_DOUBLE, unused);
  const std::vector<double> y =
      gather_items(world, me, nprocs, mine.y.data(), na, 1, MPI_DOUBLE, unused);
  whole.block_pq =
      gather_items(world, me, nprocs, mine.block_pq.data(), 2 * nblocks, 1, MPI_LMP_TAGINT, unused);
  whole.block = gather_items(world, me, nprocs, mine.block.data(), nblocks, BB, MPI_DOUBLE, unused);
  if (me != 0) return;
  // the whole in ID order, and where each received atom's entries go in it
  const int n = (int) tags.size();
  std::vector<int> by_id(n);
  std::iota(by_id.begin(), by_id.end(), 0);
  std::sort(by_id.begin(), by_id.end(), [&tags](int a, int b) { return tags[a] < tags[b]; });
  whole.tag.resize(n);
  whole.x.resize(n);
  whole.y.resize(n);
  place.assign((size_t) n * B, 0);
  for (int k = 0; k < n; k++) {
    const int a = by_id[k];
    if (k > 0 && tags[a] == whole.tag[k - 1])
      error->one(FLERR,
                 "Fix sinter/overdamped: precond factor: atom ID {} is owned twice; "
                 "the atoms need unique IDs (atom_modify id yes)",
                 tags[a]);
    whole.tag[k] = tags[a];
    whole.x[k] = x[a];
    whole.y[k] = y[a];
    for (int e = 0; e < B; e++) place[(size_t) a * B + e] = k * B + e;
  }
  counts.assign(nprocs, 0);
  displs.assign(nprocs, 0);
  for (int r = 0, offset = 0; r < nprocs; r++) {
    counts[r] = atoms_of[r] * B;
    displs[r] = offset;
    offset += counts[r];
  }
  buffer.assign((size_t) n * B, 0.0);
  const auto index_of = [&whole](tagint id) {
    const auto it = std::lower_bound(whole.tag.begin(), whole.tag.end(), id);
    return it != whole.tag.end() && *it == id ? (int) (it - whole.tag.begin()) : -1;
  };
  const size_t nb = whole.block.size();
  p.resize(nb);
  q.resize(nb);
  for (size_t k = 0; k < nb; k++) {
    p[k] = index_of(whole.block_pq[2 * k]);
    q[k] = index_of(whole.block_pq[2 * k + 1]);
  }
}

/* ----------------------------------------------------------------------
   a vector of the unknowns to rank 0 (in the whole's order), and back
------------------------------------------------------------------------- */

void FactorGather::gather(const double *local, double *global)
{
  MPI_Gatherv(local, nlocal_entries, MPI_DOUBLE, buffer.data(), counts.data(), displs.data(),
              MPI_DOUBLE, 0, world);
  if (comm->me != 0) return;
  const size_t n = buffer.size();
  for (size_t k = 0; k < n; k++) global[place[k]] = buffer[k];
}

void FactorGather::scatter(const double *global, double *local)
{
  if (comm->me == 0) {
    const size_t n = buffer.size();
    for (size_t k = 0; k < n; k++) buffer[k] = global[place[k]];
  }
  MPI_Scatterv(buffer.data(), counts.data(), displs.data(), MPI_DOUBLE, local, nlocal_entries,
               MPI_DOUBLE, 0, world);
}
