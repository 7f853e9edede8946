/* ----------------------------------------------------------------------
   sinternet: the free contact clusters of fix sinter/overdamped (see
   free_clusters.h and doc/fix_sinter_overdamped.md).

   This file is part of sinternet, distributed under the GNU General Public
   License version 2 or later (see LICENSE).
------------------------------------------------------------------------- */

#include "free_clusters.h"

#include "atom.h"
#include "comm.h"
#include "domain.h"
#include "memory.h"

#include <algorithm>
#include <cmath>
#include <map>

using namespace LAMMPS_NS;

namespace {
// per cluster, one global sum of: m, m x (3), m v (3), L about the origin (3), J about the
// origin (6: xx yy zz xy xz yz); the centre-of-mass values follow by the parallel-axis theorem
constexpr int NS = 16;
// per cluster: centre of mass (3), mean velocity (3), angular velocity (3)
constexpr int NM = 9;
}    // namespace

/* ---------------------------------------------------------------------- */

FreeClusters::FreeClusters(LAMMPS *lmp) : Pointers(lmp), label_(nullptr), nmax_(0), nclus(0) {}

FreeClusters::~FreeClusters()
{
  memory->destroy(label_);
}

void FreeClusters::grow(int nmax)
{
  if (nmax <= nmax_) return;
  nmax_ = nmax;
  memory->grow(label_, nmax_, "sinter/overdamped:label");
}

/* ----------------------------------------------------------------------
   label propagation over the contacts and across ranks: per round, the
   components of this rank's links (union-find over owned and ghost atoms,
   one pass over the links) take the smallest label of their atoms; the
   labels then go to the owners and back to the ghosts, until no owned
   label changes anywhere
------------------------------------------------------------------------- */

void FreeClusters::relabel(const std::vector<ViscousOperator::Link> &links, int groupbit,
                           int newton, const Exchange &exchange)
{
  const int nlocal = atom->nlocal;
  const int nall = nlocal + atom->nghost;
  const int *mask = atom->mask;
  const tagint *tag = atom->tag;
  double *label = label_;

  for (int i = 0; i < nlocal; i++) label[i] = (mask[i] & groupbit) ? (double) tag[i] : 0.0;
  exchange(false);
  std::vector<double> old(nlocal);
  while (true) {
    for (int i = 0; i < nlocal; i++) old[i] = label[i];
    local_components(links, nall);
    if (newton) exchange(true);
    exchange(false);
    int local = 0, any;
    for (int i = 0; i < nlocal; i++)
      if (label[i] != old[i]) local = 1;
    MPI_Allreduce(&local, &any, 1, MPI_INT, MPI_MAX, world);
    if (!any) break;
  }
  index_clusters();
}

/* every atom (owned or ghost) of a component of the links takes the smallest label in it */

void FreeClusters::local_components(const std::vector<ViscousOperator::Link> &links, int nall)
{
  double *label = label_;
  root_.resize(nall);
  for (int k = 0; k < nall; k++) root_[k] = k;
  const auto find = [this](int k) {
    while (root_[k] != k) {
      root_[k] = root_[root_[k]];    // (path halving)
      k = root_[k];
    }
    return k;
  };
  for (const auto &l : links) {
    // (a link without viscosity couples nothing: a gap that does not close in the step)
    if (l.c.cn == 0.0 && l.c.ct == 0.0) continue;
    const int a = find(l.i), b = find(l.j);
    if (a == b) continue;
    // the root keeps the smaller label of the two
    const double m = std::min(label[a], label[b]);
    label[a] = label[b] = m;
    root_[std::max(a, b)] = std::min(a, b);
  }
  for (int k = 0; k < nall; k++) label[k] = label[find(k)];
}

/* ----------------------------------------------------------------------
   the global list of the labels of clusters with >= 2 atoms (local counts
   per label, gathered) and every owned atom's index in it
------------------------------------------------------------------------- */

void FreeClusters::index_clusters()
{
  const int nlocal = atom->nlocal;
  const double *label = label_;
  std::map<double, double> count;
  for (int i = 0; i < nlocal; i++)
    if (label[i] > 0.0) count[label[i]] += 1.0;
  std::vector<double> send;
  for (auto &kv : count) {
    send.push_back(kv.first);
    send.push_back(kv.second);
  }
  int nsend = (int) send.size();
  std::vector<int> counts(comm->nprocs), displs(comm->nprocs);
  MPI_Allgather(&nsend, 1, MPI_INT, counts.data(), 1, MPI_INT, world);
  int total = 0;
  for (int p = 0; p < comm->nprocs; p++) {
    displs[p] = total;
    total += counts[p];
  }
  std::vector<double> recv(total > 0 ? total : 1);
  MPI_Allgatherv(send.data(), nsend, MPI_DOUBLE, recv.data(), counts.data(), displs.data(),
                 MPI_DOUBLE, world);
  count.clear();
  for (int o = 0; o < total; o += 2) count[recv[o]] += recv[o + 1];
  std::map<double, int> index;
  for (auto &kv : count)
    if (kv.second >= 2.0) {
      const int k = (int) index.size();
      index[kv.first] = k;
    }
  nclus = (int) index.size();
  sizes.assign(nclus, 0.0);
  labels.assign(nclus, 0.0);
  for (auto &kv : index) {
    labels[kv.second] = kv.first;
    sizes[kv.second] = count[kv.first];
  }
  cluster_of.assign(nlocal, -1);
  for (int i = 0; i < nlocal; i++) {
    auto it = index.find(label[i]);
    if (label[i] > 0.0 && it != index.end()) cluster_of[i] = it->second;
  }
}

/* ----------------------------------------------------------------------
   zero momentum and angular momentum of every free cluster (null space)
------------------------------------------------------------------------- */

void FreeClusters::project(double inertia, double *const *live)
{
  remove_rigid(inertia, live, atom->v, atom->omega, false);
}

void FreeClusters::remove_resultants(double inertia, double *const *live)
{
  remove_rigid(inertia, live, atom->f, atom->torque, true);
}

/* ----------------------------------------------------------------------
   velocities (forces false): lin = v, ang = omega; the cluster's rigid
   motion (u, W) from its momentum and angular momentum, subtracted as
   v -= u + W x d, omega -= W.  Forces (true): lin = f, ang = torque; (u, W)
   from the net force and torque (the rigid motion whose mass-weighted
   "momentum" they are), subtracted as f -= m (u + W x d), torque -= I W, so
   that f carries no part along a rigid motion of the cluster
------------------------------------------------------------------------- */

void FreeClusters::remove_rigid(double inertia, double *const *live, double **lin, double **ang,
                                bool forces)
{
  if (nclus == 0) return;
  const int nlocal = atom->nlocal;
  const double *rmass = atom->rmass;
  const double *radius = atom->radius;
  double **x = atom->x;
  const imageint *image = atom->image;
  const int dim = domain->dimension;

  std::vector<double> sums((size_t) nclus * NS, 0.0), tot((size_t) nclus * NS);
  xunwrap.resize(3 * (size_t) nlocal);
  for (int i = 0; i < nlocal; i++) {
    const int c = cluster_of[i];
    if (c < 0) continue;
    double *xu = &xunwrap[3 * i];
    domain->unmap(x[i], image[i], xu);
    if (dim == 2) xu[2] = 0.0;
    double *s = &sums[(size_t) c * NS];
    const double m = rmass[i];
    // spins take part only where they are unknowns of the solve
    const bool spin = live[i][5] != 0.0 || live[i][3] != 0.0 || live[i][4] != 0.0;
    const double I = spin ? inertia * m * radius[i] * radius[i] : 0.0;
    const double wl = forces ? 1.0 : m;                   // the weight of lin in the sums
    const double wa = forces ? (spin ? 1.0 : 0.0) : I;    // ... and of ang
    const double *a = lin[i], *b = ang[i];
    s[0] += m;
    for (int k = 0; k < 3; k++) {
      s[1 + k] += m * xu[k];
      s[4 + k] += wl * a[k];
    }
    s[7] += wl * (xu[1] * a[2] - xu[2] * a[1]) + wa * b[0];
    s[8] += wl * (xu[2] * a[0] - xu[0] * a[2]) + wa * b[1];
    s[9] += wl * (xu[0] * a[1] - xu[1] * a[0]) + wa * b[2];
    const double dd = xu[0] * xu[0] + xu[1] * xu[1] + xu[2] * xu[2];
    s[10] += m * (dd - xu[0] * xu[0]) + I;
    s[11] += m * (dd - xu[1] * xu[1]) + I;
    s[12] += m * (dd - xu[2] * xu[2]) + I;
    s[13] -= m * xu[0] * xu[1];
    s[14] -= m * xu[0] * xu[2];
    s[15] -= m * xu[1] * xu[2];
  }
  MPI_Allreduce(sums.data(), tot.data(), nclus * NS, MPI_DOUBLE, MPI_SUM, world);

  std::vector<double> motion((size_t) nclus * NM, 0.0);
  rigid_motion(tot, motion);

  // remove the rigid motion: lin -= w (u + W x (x - x_cm)), ang -= w W (where spins are
  // unknowns), w = 1 (velocities) or the mass and the moment of inertia (forces)
  for (int i = 0; i < nlocal; i++) {
    const int c = cluster_of[i];
    if (c < 0) continue;
    const double *mo = &motion[(size_t) c * NM];
    const double *xu = &xunwrap[3 * i];
    const double d[3] = {xu[0] - mo[0], xu[1] - mo[1], dim == 2 ? 0.0 : xu[2] - mo[2]};
    const double *W = mo + 6;
    const double m = forces ? rmass[i] : 1.0;
    const double I = forces ? inertia * rmass[i] * radius[i] * radius[i] : 1.0;
    lin[i][0] -= m * (mo[3] + W[1] * d[2] - W[2] * d[1]);
    lin[i][1] -= m * (mo[4] + W[2] * d[0] - W[0] * d[2]);
    if (dim == 3) lin[i][2] -= m * (mo[5] + W[0] * d[1] - W[1] * d[0]);
    for (int k = 0; k < 3; k++)
      if (live[i][3 + k] != 0.0) ang[i][k] -= I * W[k];
  }
}

/* ----------------------------------------------------------------------
   per cluster: centre of mass, mean velocity u, angular velocity
   W = J_cm^-1 L_cm (0 when the domain is periodic in the plane of motion)
------------------------------------------------------------------------- */

void FreeClusters::rigid_motion(const std::vector<double> &tot, std::vector<double> &motion) const
{
  const int dim = domain->dimension;
  const bool rotations =
      !(domain->xperiodic || domain->yperiodic || (dim == 3 && domain->zperiodic));
  for (int c = 0; c < nclus; c++) {
    const double *s = &tot[(size_t) c * NS];
    double *mo = &motion[(size_t) c * NM];
    const double M = s[0];
    if (!(M > 0.0)) continue;
    for (int k = 0; k < 3; k++) {
      mo[k] = s[1 + k] / M;
      mo[3 + k] = s[4 + k] / M;
    }
    if (dim == 2) mo[5] = 0.0;
    if (!rotations) continue;
    const double *xc = mo, *u = mo + 3;
    // L_cm = L_o - M x_cm x u ; J_cm = J_o - M (|x_cm|^2 1 - x_cm x_cm^T)
    const double L[3] = {s[7] - M * (xc[1] * u[2] - xc[2] * u[1]),
                         s[8] - M * (xc[2] * u[0] - xc[0] * u[2]),
                         s[9] - M * (xc[0] * u[1] - xc[1] * u[0])};
    const double dd = xc[0] * xc[0] + xc[1] * xc[1] + xc[2] * xc[2];
    const double a = s[10] - M * (dd - xc[0] * xc[0]), b = s[11] - M * (dd - xc[1] * xc[1]),
                 cc = s[12] - M * (dd - xc[2] * xc[2]);
    const double xy = s[13] + M * xc[0] * xc[1], xz = s[14] + M * xc[0] * xc[2],
                 yz = s[15] + M * xc[1] * xc[2];
    double *W = mo + 6;
    if (dim == 2) {
      if (cc > 0.0) W[2] = L[2] / cc;
    } else {
      // symmetric 3x3 solve by Cramer's rule, regularised for collinear clusters
      const double eps = 1.0e-12 * (a + b + cc);
      const double A = a + eps, B = b + eps, C = cc + eps;
      const double det = A * (B * C - yz * yz) - xy * (xy * C - yz * xz) + xz * (xy * yz - B * xz);
      if (det > 0.0) {
        const double inv[3][3] = {{B * C - yz * yz, xz * yz - xy * C, xy * yz - xz * B},
                                  {xz * yz - xy * C, A * C - xz * xz, xy * xz - A * yz},
                                  {xy * yz - xz * B, xy * xz - A * yz, A * B - xy * xy}};
        for (int r = 0; r < 3; r++)
          W[r] = (inv[r][0] * L[0] + inv[r][1] * L[1] + inv[r][2] * L[2]) / det;
      }
    }
  }
}

/* ---------------------------------------------------------------------- */

FreeClusters::Resultant FreeClusters::largest_resultant(double *const *f) const
{
  Resultant res{0.0, 0, 0.0};
  if (nclus == 0) return res;
  const int nlocal = atom->nlocal;
  std::vector<double> sums((size_t) nclus * 3, 0.0), tot((size_t) nclus * 3);
  for (int i = 0; i < nlocal; i++) {
    const int c = cluster_of[i];
    if (c < 0) continue;
    for (int k = 0; k < 3; k++) sums[3 * c + k] += f[i][k];
  }
  MPI_Allreduce(sums.data(), tot.data(), 3 * nclus, MPI_DOUBLE, MPI_SUM, world);
  for (int c = 0; c < nclus; c++) {
    const double *F = &tot[3 * c];
    const double mag = std::sqrt(F[0] * F[0] + F[1] * F[1] + F[2] * F[2]);
    if (mag > res.force) res = Resultant{mag, (int) sizes[c], labels[c]};
  }
  return res;
}
