/* -*- c++ -*- ------------------------------------------------------------
   sinternet: the free contact clusters of fix sinter/overdamped and the
   projection of their rigid-body motion (the null space of the viscous
   matrix): zero momentum and, unless the domain is periodic in the plane
   of motion, zero angular momentum per cluster.

   Clusters are labelled by label propagation over the contacts and across
   ranks; the fix moves the labels between ranks (its comm callbacks read
   and write label()), through the exchange callable given to relabel().

   This file is part of sinternet, distributed under the GNU General Public
   License version 2 or later (see LICENSE).
------------------------------------------------------------------------- */

#ifndef SINTERNET_FREE_CLUSTERS_H
#define SINTERNET_FREE_CLUSTERS_H

#include "pointers.h"
#include "viscous_operator.h"

#include <functional>
#include <vector>

namespace LAMMPS_NS {

class FreeClusters : protected Pointers {
 public:
  // exchange(false): forward comm of the labels to the ghosts; exchange(true): reverse comm
  // of the ghost labels to their owners (keeping the smaller one)
  using Exchange = std::function<void(bool reverse)>;

  FreeClusters(class LAMMPS *);
  ~FreeClusters() override;
  FreeClusters(const FreeClusters &) = delete;
  FreeClusters &operator=(const FreeClusters &) = delete;

  void grow(int nmax);    // the label array, owned + ghost atoms
  double *label() { return label_; }

  // cluster labels (smallest atom ID of each contact cluster; 0 for clusters touching an atom
  // outside the group) and every owned atom's index in the global list of clusters of >= 2
  // atoms
  void relabel(const std::vector<ViscousOperator::Link> &links, int groupbit, int newton,
               const Exchange &exchange);

  // v -= u + W x (x - x_cm), omega -= W per free cluster (u, W: the cluster's mean velocity
  // and angular velocity with the moments of inertia inertia m R^2); live[i][d] != 0 marks the
  // velocity components d (0..2 v, 3..5 omega) that are unknowns of the solve: spins take
  // part only there
  void project(double inertia, double *const *live);

  // the largest net force |sum f| over the free clusters (f: per atom, 3 components), the
  // cluster's size and label (its smallest atom ID); 0 without clusters
  struct Resultant {
    double force;
    int size;
    double label;
  };
  Resultant largest_resultant(double *const *f) const;
  // f and torque lose their part along every free cluster's rigid motions (the net force
  // and torque, mass-weighted: f -= m (a + alpha x d), torque -= I alpha)
  void remove_resultants(double inertia, double *const *live);

  int count() const { return nclus; }
  // the work arrays (the label array is the fix's to count: nmax entries)
  double memory_usage() const
  {
    return (double) (cluster_of.capacity() + root_.capacity()) * sizeof(int) +
        (double) (xunwrap.capacity() + sizes.capacity() + labels.capacity()) * sizeof(double);
  }
  int nlabelled() const { return (int) cluster_of.size(); }

 private:
  double *label_;
  int nmax_;
  std::vector<int> cluster_of;    // owned atom -> index of its cluster of >= 2 atoms, or -1
  int nclus;                      // number of such clusters
  std::vector<double> xunwrap;    // unwrapped positions of the owned atoms
  std::vector<double> sizes;      // atoms per cluster
  std::vector<double> labels;     // the label of each cluster

  std::vector<int> root_;    // union-find of the local components (owned + ghost atoms)

  void local_components(const std::vector<ViscousOperator::Link> &links, int nall);
  void index_clusters();
  void rigid_motion(const std::vector<double> &tot, std::vector<double> &motion) const;
  void remove_rigid(double inertia, double *const *live, double **lin, double **ang, bool forces);
};

}    // namespace LAMMPS_NS

#endif
