/* -*- c++ -*- ------------------------------------------------------------
   sinternet: the interface matrix of 'precond factor' on MPI rank 0.

   The factor of C + beta M keeps the m -> 0 limit only if it is the exact
   inverse over the whole layer (a mechanism of C spans any subdomain
   boundary).  Every rank eliminates the atoms that touch no other rank's
   atom; the rest, the interface, meet on rank 0: every rank sends its
   interface atoms and its blocks of their Schur complement there, rank 0
   factorises the sum, and every preconditioner product gathers the
   interface's entries there and scatters their solution back.  Blocks are
   keyed by atom ID, so that a contact with another rank's atom lands on its
   owner's rows.

   This file is part of sinternet, distributed under the GNU General Public
   License version 2 or later (see LICENSE).
------------------------------------------------------------------------- */

#ifndef SINTERNET_FACTOR_GATHER_H
#define SINTERNET_FACTOR_GATHER_H

#include "pointers.h"
#include "sparse_ldl.h"

#include <array>
#include <vector>

namespace LAMMPS_NS {

class FactorGather : protected Pointers {
 public:
  FactorGather(class LAMMPS *lmp) : Pointers(lmp) {}

  // what one rank holds of the matrix: its atoms (ID, centre x, y) and its blocks, rows of
  // atom p and columns of atom q (row-major; p == q: a diagonal block; blocks of one (p, q)
  // are summed)
  struct Share {
    std::vector<tagint> tag;
    std::vector<double> x, y;
    std::vector<tagint> block_pq;    // p, q per block
    std::vector<std::array<double, SinterLDL::BB>> block;
  };

  // gather every rank's share on rank 0 (collective).  There, whole gets the atoms in ID
  // order (index k: the k-th smallest ID) and every block, and p, q the indices in whole of
  // each block's two atoms (-1: an ID that no rank sent as an atom)
  void collect(const Share &mine, Share &whole, std::vector<int> &p, std::vector<int> &q);
  // collective: rank 0's global (B entries per atom of whole, in its order) from every rank's
  // local (B entries per atom of its share, in its order), and back
  void gather(const double *local, double *global);
  void scatter(const double *global, double *local);

 private:
  std::vector<int> counts, displs;    // rank 0: entries sent by each rank, and their offsets
  std::vector<int> place;             // rank 0: received entry -> entry of the whole
  std::vector<double> buffer;         // rank 0: the entries as received
  int nlocal_entries = 0;
};

}    // namespace LAMMPS_NS

#endif
