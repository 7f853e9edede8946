/* -*- c++ -*- ------------------------------------------------------------
   sinternet: a sparse block LDL^T factorisation of a symmetric positive
   definite matrix of 3 x 3 blocks (the preconditioner 'precond factor' of fix
   sinter/overdamped: C + beta M of a 2d layer, one block per particle: v_x,
   v_y, omega_z), with a nested-dissection ordering of the particles by their
   positions.

   The factorisation is the up-looking one (block row k of L from a sparse
   triangular solve with the rows before it, along the elimination tree of
   the particles); D is block diagonal, each block factorised by Cholesky
   without pivoting, so a block that is not positive definite is reported,
   not hidden.  A partial factorisation keeps the last particles of the
   order (the interface of an MPI rank's part of the layer): it eliminates
   the others only and returns the Schur complement of the kept ones, and
   its solve is split in two around the kept entries' own solve.  Nothing
   here knows LAMMPS.

   This file is part of sinternet, distributed under the GNU General Public
   License version 2 or later (see LICENSE).
------------------------------------------------------------------------- */

#ifndef SINTERNET_SPARSE_LDL_H
#define SINTERNET_SPARSE_LDL_H

#include <vector>

namespace SinterLDL {

constexpr int B = 3;         // the block size (entries per particle)
constexpr int BB = B * B;    // values per block

// The order of the particles for the factorisation: recursive bisection of the particles
// (x, y: their centres) across the longer side of their bounding box, each half ordered
// before the separator (the particles of the first half with a neighbour in the second).
// adj_ptr / adj: the neighbours of every particle (compressed rows).  Returns the new order:
// order[k] = the particle eliminated k-th.
std::vector<int> nested_dissection(const std::vector<double> &x, const std::vector<double> &y,
                                   const std::vector<int> &adj_ptr, const std::vector<int> &adj);

class Factor {
 public:
  // Factorise P A P^T = L D L^T.  A: n x n blocks, symmetric; its blocks A(r, c) with r <= c
  // by block columns (col_ptr, row; value: BB numbers per block, row-major), in the original
  // numbering; duplicates are summed.  perm[k] = the original block eliminated k-th.
  // Returns false if a diagonal block of D is not positive definite (failed_block() says
  // which).  nkeep > 0: the last nkeep blocks of perm are kept, not eliminated; schur() then
  // holds A_KK - A_KE A_EE^-1 A_EK over them.
  bool factorize(int n, const std::vector<int> &col_ptr, const std::vector<int> &row,
                 const std::vector<double> &value, const std::vector<int> &perm, int nkeep = 0);
  // x = A^-1 b (B n entries, the original numbering; b and x may be the same array); nkeep 0
  void solve(const double *b, double *x) const;
  // the solve of a partial factorisation, in two halves: forward() takes b (the original
  // numbering) and gives c = b_K - A_KE A_EE^-1 b_E (B nkeep entries, in the order of the
  // kept blocks in perm); backward() takes x_K = S^-1 c and gives x = A^-1 b (every entry)
  void forward(const double *b, double *c) const;
  void backward(const double *xk, double *x) const;
  // the Schur complement of the kept blocks: blocks (a, b), a <= b < nkeep, row-major, at
  // (a nkeep + b) BB (rows of kept block a); empty if nkeep is 0
  const std::vector<double> &schur() const { return s; }
  long nonzeros() const { return (long) li.size() * BB; }    // entries of L below D
  int failed_block() const { return bad; }

 private:
  int n = 0, bad = -1, nkeep = 0, ne = 0;    // ne = n - nkeep: the eliminated blocks
  std::vector<int> perm, inv;                // k-th eliminated = perm[k]; inv[perm[k]] = k
  std::vector<int> lp, li;                   // the blocks of L by block columns (below D)
  std::vector<double> lx;                    // their values (BB each, row-major)
  std::vector<double> dl;                    // the Cholesky factors of the blocks of D (BB each)
  mutable std::vector<double> w;             // work vector of the solve
  std::vector<double> s;                     // the Schur complement of the kept blocks
  std::vector<int> le;                       // per block column: its entries in eliminated rows
  void permute(const std::vector<int> &col_ptr, const std::vector<int> &row,
               const std::vector<double> &value, std::vector<int> &cp, std::vector<int> &ri,
               std::vector<double> &vx) const;
  void symbolic(const std::vector<int> &cp, const std::vector<int> &ri, std::vector<int> &parent);
  void schur_update();
};

}    // namespace SinterLDL

#endif
