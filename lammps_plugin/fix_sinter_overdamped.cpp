/* ----------------------------------------------------------------------
   sinternet: fix sinter/overdamped, the inertia-free integrator of the
   Coble sintering law (used instead of fix nve/sphere).

   Every step: at its end (final_integrate, after the pair and all other
   fixes computed f and torque with the old velocities at the new
   positions) solve C dV = f for the velocity increment (C: the viscous
   matrix of all contacts, ViscousOperator; preconditioned CG, SinterCG),
   fix the null space physically (FreeClusters), choose the next step or
   check the fixed one (StepControl); at the start of the next step
   (initial_integrate) move the positions with the solved velocities (AB2
   or Euler).  Forces that no velocity balances and failed solves stop the
   run with an error naming their cause (SolveChecks).  New necks: the
   pair's viscous terms use a >= amin R_p (keyword amin, default 0.01).

   Keywords, method, singular modes, output: doc/fix_sinter_overdamped.md.

   This file is part of sinternet, distributed under the GNU General Public
   License version 2 or later (see LICENSE).
------------------------------------------------------------------------- */

#include "fix_sinter_overdamped.h"

#include "atom.h"
#include "cg_solver.h"
#include "comm.h"
#include "domain.h"
#include "error.h"
#include "force.h"
#include "memory.h"
#include "modify.h"
#include "neighbor.h"
#include "output.h"
#include "pair_sinter_coble.h"
#include "solve_checks.h"
#include "update.h"
#include "utils.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

using namespace LAMMPS_NS;
using namespace FixConst;

namespace {
constexpr double INF = std::numeric_limits<double>::infinity();
constexpr int NVEC = SINTER_NVEC;
}    // namespace

/* ---------------------------------------------------------------------- */

FixSinterOverdamped::FixSinterOverdamped(LAMMPS *lmp, int narg, char **arg) :
    Fix(lmp, narg, arg), factor(lmp), unknowns(lmp), clusters(lmp), steps(lmp), checks(lmp)
{
  for (int iarg = 3; iarg < narg; iarg += 2) {
    if (iarg + 2 > narg)
      error->all(FLERR, "Fix sinter/overdamped: keyword {} needs a value", arg[iarg]);
    parse_keyword(arg[iarg], arg[iarg + 1]);
  }
  steps.set.order = order;
  steps.check(order);
  // (precond factor: its interface atoms, told to their owners)
  factor.sum_to_owners = [this](double *per_atom) {
    commflag = COMM_ONE;
    comm_vec = per_atom;
    comm->reverse_comm(this, 1);
  };

  time_integrate = 1;
  // the neighbor lists are rebuilt every step (after the move): the skin rule of the step
  // control then has the whole half skin for the next step (step_control.cpp)
  force_reneighbor = 1;
  next_reneighbor = -1;
  scalar_flag = 1;
  vector_flag = 1;
  size_vector = 19;
  global_freq = 1;
  extscalar = 0;
  extvector = 0;
  comm_forward = NVEC;
  comm_reverse = NVEC;
  dynamic_group_allow = 0;
  create_attribute = 1;
  maxexchange = NPREV;

  FixSinterOverdamped::grow_arrays(atom->nmax);
  atom->add_callback(Atom::GROW);
  for (int i = 0; i < atom->nlocal; i++) set_arrays(i);
}

/* ---------------------------------------------------------------------- */

FixSinterOverdamped::~FixSinterOverdamped()
{
  if (modify->get_fix_by_id(id)) atom->delete_callback(id, Atom::GROW);
  memory->destroy(vprev);
  memory->destroy(vsolved);
  memory->destroy(dinv);
  memory->destroy(instant.v);
}

/* ---------------------------------------------------------------------- */

int FixSinterOverdamped::setmask()
{
  return INITIAL_INTEGRATE | FINAL_INTEGRATE | POST_RUN;
}

/* ---------------------------------------------------------------------- */

void FixSinterOverdamped::init()
{
  pair = dynamic_cast<PairSinterCoble *>(force->pair_match("sinter/coble", 0));
  if (!pair)
    error->all(FLERR,
               "Fix sinter/overdamped needs pair style sinter/coble (its viscous operator is the "
               "matrix of the solve)");
  if (!atom->radius_flag || !atom->rmass_flag || !atom->omega_flag || !atom->torque_flag)
    error->all(FLERR, "Fix sinter/overdamped requires 'atom_style sphere'");
  if (utils::strmatch(update->integrate_style, "^respa"))
    error->all(FLERR, "Fix sinter/overdamped does not support run_style respa");
  if (steps.set.young > 0.0 && force->newton_pair)
    error->all(FLERR,
               "Fix sinter/overdamped: young needs 'newton off' (the corrections of a young "
               "contact are applied by both of its owners)");
  if ((steps.set.gaps_pass() || steps.set.gaps_implicit()) && steps.set.young == 0.0)
    error->all(FLERR,
               "Fix sinter/overdamped: 'gaps {}' lets a gap pass into a young contact: set "
               "young too (e.g. young 9e-4)",
               steps.set.gaps_implicit() ? "implicit" : "pass");
  if (factor.on) factor.check_setting();
  steps.pair = pair;

  unknowns.init(domain->dimension);
  ndof = unknowns.ndof;

  // new necks: the viscous terms of the pair use a >= amin R_p (the pair's amin if larger),
  // so that a contact with a -> 0 still resists (its sintering force is exact)
  pair->set_neck_floor(neck);
  if (steps.set.gaps_implicit() && !(pair->neck_min() > 0.0))
    error->all(FLERR,
               "Fix sinter/overdamped: 'gaps implicit' needs a minimum neck (a gap closing "
               "within a step resists with the law at a = amin R_p): set amin > 0 (e.g. the "
               "default 0.01)");
  if (comm->me == 0 && neck > 0.0 && pair->neck_min() == neck)
    utils::logmesg(lmp,
                   "fix sinter/overdamped: viscous terms of necks below a = {:g} R_p use "
                   "a = {:g} R_p (fix keyword amin)\n",
                   neck, neck);
  warn_large_layer();
}

/* ---------------------------------------------------------------------- */

void FixSinterOverdamped::setup(int /*vflag*/)
{
  insetup = true;
  steps.first = adaptive && steps.set.gaps_implicit() && dtprev == 0.0;
  // (a run writes its dumps at setup)
  const bool output_now = steps.set.young > 0.0 && output->ndump > 0;
  if (steps.set.young > 0.0) keep_state(instant.start);
  if (output_now) solve_instant();
  young_dt = steps.set.young > 0.0 ? young_step_guess() : update->dt;
  solve();
  if (steps.set.young > 0.0)
    step_and_young(young_dt);
  else if (adaptive)
    choose_dt();
  else
    steps.check_fixed(op, vsolved, update->dt, order);
  if (output_now) pair->cache_velocities(instant.v);
  steps.first = false;
  insetup = false;
  next_reneighbor = update->ntimestep + 1;
}

/* ----------------------------------------------------------------------
   x += V dt with the velocities solved at the end of the previous step
------------------------------------------------------------------------- */

void FixSinterOverdamped::initial_integrate(int /*vflag*/)
{
  double **x = atom->x;
  double **v = atom->v;
  const int *mask = atom->mask;
  const int nlocal = atom->nlocal;
  const double dt = update->dt;
  bool ab2 = order == 2 && dtprev > 0.0;
  const double r = ab2 ? dt / dtprev : 0.0;
  // a step ratio above growth (resume yes, after an event; dtmin): outside the stability
  // analysis of variable-step AB2, so explicit Euler
  if (ab2 && r > steps.set.growth * (1.0 + 1.0e-12)) ab2 = false;
  if (ab2) {
    // AB2 extrapolates the velocity linearly over the step; where it changed by more than
    // itself since the last step (a new neck, whose motion stops within a few steps) the
    // correction -r/2 dt (V_n - V_n-1) can outweigh dt V_n and move the pair backwards: it
    // opened new contacts that then landed again, step after step.  A step on which that
    // correction moves some atom by more than the landing overlap is explicit Euler
    // (velocities passing smoothly through zero move atoms by far less).
    const double *radius = atom->radius;
    int jump = 0;
    for (int i = 0; i < nlocal && !jump; i++) {
      if (!(mask[i] & groupbit) || vprev[i][PREV_SET] == 0.0) continue;
      double d2 = 0.0, v2 = 0.0;
      for (int k = 0; k < 3; k++) {
        const double d = v[i][k] - vprev[i][k];
        d2 += d * d;
        v2 += v[i][k] * v[i][k];
      }
      const double shift = 0.5 * r * dt * std::sqrt(d2);
      if (d2 > v2 && shift > steps.landing_overlap() * radius[i]) jump = 1;
    }
    int any = 0;
    MPI_Allreduce(&jump, &any, 1, MPI_INT, MPI_MAX, world);
    if (any) ab2 = false;
  }
  const double c1 = 1.0 + 0.5 * r, c0 = -0.5 * r;
  SolveChecks::Swing swing;
  for (int i = 0; i < nlocal; i++) {
    if (!(mask[i] & groupbit)) continue;
    const bool two = ab2 && vprev[i][PREV_SET] != 0.0;
    double d[3];
    for (int k = 0; k < 3; k++) d[k] = dt * (two ? c1 * v[i][k] + c0 * vprev[i][k] : v[i][k]);
    for (int k = 0; k < 3; k++) x[i][k] += d[k];
    swing.add(&vprev[i][PREV_SWING], d, v[i], vprev[i], atom->radius[i], atom->tag[i]);
    for (int k = 0; k < 3; k++) vprev[i][k] = v[i][k];
    vprev[i][PREV_SET] = 1.0;
  }
  checks.swinging(swing);
  dtprev = dt;
}

/* ----------------------------------------------------------------------
   per-atom previous velocities: they move with the atoms
------------------------------------------------------------------------- */

void FixSinterOverdamped::grow_arrays(int n)
{
  memory->grow(vprev, n, NPREV, "sinter/overdamped:vprev");
}

void FixSinterOverdamped::copy_arrays(int i, int j, int /*delflag*/)
{
  for (int k = 0; k < NPREV; k++) vprev[j][k] = vprev[i][k];
}

void FixSinterOverdamped::set_arrays(int i)
{
  for (int k = 0; k < NPREV; k++) vprev[i][k] = 0.0;
}

int FixSinterOverdamped::pack_exchange(int i, double *buf)
{
  for (int k = 0; k < NPREV; k++) buf[k] = vprev[i][k];
  return NPREV;
}

int FixSinterOverdamped::unpack_exchange(int nlocal, double *buf)
{
  for (int k = 0; k < NPREV; k++) vprev[nlocal][k] = buf[k];
  return NPREV;
}

/* ---------------------------------------------------------------------- */

void FixSinterOverdamped::final_integrate()
{
  const bool output_now = steps.set.young > 0.0 && update->ntimestep == output->next_dump_any;
  if (steps.set.young > 0.0) keep_state(instant.start);
  if (output_now) solve_instant();
  young_dt = steps.set.young > 0.0 ? young_step_guess() : update->dt;
  solve();
  if (steps.set.young > 0.0)
    step_and_young(young_dt);
  else if (adaptive)
    choose_dt();
  else
    steps.check_fixed(op, vsolved, update->dt, order);
  if (output_now) pair->cache_velocities(instant.v);
  next_reneighbor = update->ntimestep + 1;
}

/* ----------------------------------------------------------------------
   with young contacts the pair reports the balance at the last positions
   after the run too (write_dump, compute pair/local from Python), unless
   the last step solved it for its dumps already: solved from the last
   step's start, kept in final_integrate, as on a dump step
------------------------------------------------------------------------- */

void FixSinterOverdamped::post_run()
{
  if (!(steps.set.young > 0.0) || instant.at == update->ntimestep) return;
  if (instant.start.size() != (size_t) 12 * atom->nlocal) return;
  solve_instant(&instant.start);
  pair->cache_velocities(instant.v);
}

/* ----------------------------------------------------------------------
   v, omega, f and torque of the owned atoms, 12 per atom (keep_state), and
   back (restore_state: the forces of every owned atom and, with velocities,
   the velocities of the group's atoms; the others are walls)
------------------------------------------------------------------------- */

void FixSinterOverdamped::keep_state(std::vector<double> &into) const
{
  const int nlocal = atom->nlocal;
  double **v = atom->v, **omega = atom->omega, **f = atom->f, **torque = atom->torque;
  into.resize((size_t) 12 * nlocal);
  for (int i = 0; i < nlocal; i++) {
    double *s = &into[(size_t) 12 * i];
    for (int d = 0; d < 3; d++) {
      s[d] = v[i][d];
      s[3 + d] = omega[i][d];
      s[6 + d] = f[i][d];
      s[9 + d] = torque[i][d];
    }
  }
}

void FixSinterOverdamped::restore_state(const std::vector<double> &from, bool velocities)
{
  const int nlocal = atom->nlocal;
  const int *mask = atom->mask;
  double **v = atom->v, **omega = atom->omega, **f = atom->f, **torque = atom->torque;
  for (int i = 0; i < nlocal; i++) {
    const double *s = &from[(size_t) 12 * i];
    const bool moves = velocities && (mask[i] & groupbit);
    for (int d = 0; d < 3; d++) {
      f[i][d] = s[6 + d];
      torque[i][d] = s[9 + d];
      if (!moves) continue;
      v[i][d] = s[d];
      omega[i][d] = s[3 + d];
    }
  }
}

/* ---------------------------------------------------------------------- */

void FixSinterOverdamped::grow()
{
  if (atom->nmax <= nmax) return;
  nmax = atom->nmax;
  memory->grow(vsolved, nmax, NVEC, "sinter/overdamped:vsolved");
  memory->grow(dinv, nmax, NVEC, "sinter/overdamped:dinv");
  if (steps.set.young > 0.0) memory->grow(instant.v, nmax, NVEC, "sinter/overdamped:vinstant");
  clusters.grow(nmax);
}

/* ----------------------------------------------------------------------
   contacts (and, for the step control, near pairs) from the pair's list;
   a change of the contacting ID pairs means the clusters must be relabelled
------------------------------------------------------------------------- */

void FixSinterOverdamped::build_links()
{
  NeighList *list = pair->neighbor_list();
  if (!list) error->all(FLERR, "Fix sinter/overdamped: the pair style has no neighbor list yet");
  const ViscousOperator::Atoms atoms{atom->x,   atom->radius, atom->type,
                                     atom->tag, atom->nlocal, atom->nghost};
  double checksum = 0.0;
  const double count =
      op.build(list, atoms, *pair, force->newton_pair, domain->dimension, ndof, true, checksum);
  const double loc[2] = {count, checksum};
  double glob[2];
  MPI_Allreduce(loc, glob, 2, MPI_DOUBLE, MPI_SUM, world);
  if (glob[0] != ncontacts || glob[1] != contact_checksum) relabel = true;
  ncontacts = glob[0];
  contact_checksum = glob[1];
}

/* ----------------------------------------------------------------------
   out = C in on owned atoms.  in, out: CG vectors (ndof entries per atom);
   in is given on the owned atoms (its ghost entries are filled here), out
   holds nall + 1 atoms (ghosts: summed and sent back with newton on; the
   last one is the scratch slot of the dropped shares)
------------------------------------------------------------------------- */

double FixSinterOverdamped::apply(double *in, double *out)
{
  commflag = COMM_VEC;
  comm_vec = in;
  comm->forward_comm(this, ndof);
  const double form = op.apply(in, out);
  if (force->newton_pair) {
    commflag = COMM_VEC;
    comm_vec = out;
    comm->reverse_comm(this, ndof);
  }
  return form;
}

/* ---------------------------------------------------------------------- */

void FixSinterOverdamped::forward(double **a, int mode)
{
  commflag = mode;
  comm_array = a;
  comm->forward_comm(this, mode == COMM_ALL ? NVEC : ndof);
}

/* ----------------------------------------------------------------------
   the free clusters (for the consistency check before the solve and the
   momentum projection after it).  They change only when contacts form or
   break, and their local indices only when the atoms are re-sorted (a
   neighbor-list build): relabel only then
------------------------------------------------------------------------- */

void FixSinterOverdamped::label_clusters()
{
  if (relabel || neighbor->ago == 0 || clusters.nlabelled() != atom->nlocal) {
    const FreeClusters::Exchange exchange = [this](bool reverse) {
      commflag = COMM_LABEL;
      if (reverse)
        comm->reverse_comm(this, 1);
      else
        comm->forward_comm(this, 1);
    };
    clusters.relabel(op.links(), groupbit, force->newton_pair, exchange);
    nclusters = clusters.count();
  }
  relabel = false;
}

/* ----------------------------------------------------------------------
   the ghosts take the solved velocities too, and the pair evaluates
   single() with them: dumps (compute pair/local), computes and the step
   control all see one velocity field
------------------------------------------------------------------------- */

void FixSinterOverdamped::share_velocities()
{
  const int nlocal = atom->nlocal;
  const int nall = nlocal + atom->nghost;
  double **v = atom->v;
  double **omega = atom->omega;
  for (int i = 0; i < nlocal; i++)
    for (int k = 0; k < 3; k++) {
      vsolved[i][k] = v[i][k];
      vsolved[i][3 + k] = omega[i][k];
    }
  forward(vsolved, COMM_ALL);
  for (int i = nlocal; i < nall; i++)
    for (int k = 0; k < 3; k++) {
      v[i][k] = vsolved[i][k];
      omega[i][k] = vsolved[i][3 + k];
    }
  pair->cache_velocities();
}

/* ----------------------------------------------------------------------
   the adaptive step from the solved velocities (vsolved: owned and ghost
   atoms, end of solve())
------------------------------------------------------------------------- */

void FixSinterOverdamped::choose_dt()
{
  const double old = update->dt;
  const double dt = steps.choose(op, vsolved, old, !insetup || dtprev > 0.0);
  if (dt != old) steps.set_dt(dt, this);
}

double FixSinterOverdamped::compute_scalar()
{
  return last_iter;
}

double FixSinterOverdamped::compute_vector(int n)
{
  switch (n) {
    case 0:
      return last_iter;
    case 1:
      return last_residual;
    case 2:
      return update->dt;
    case 3:
      return ncontacts;
    case 4:
      return (double) total_iter;
    case 5:
      return nclusters;
    case 6:
      return steps.rule;
    case 7:
      return steps.rule_h;
    case 8:
      return last_young;
    case 9:
      return (double) total_newton;
    case 10:
      return closing_gaps;
    case 11:
      return (double) factor.count();
    case 12:
      return checks.rounding_removed;
    case 13:
      return (double) v0_starts;
    case 14:
      return factor.on ? factor.shift_in_use() : 0.0;
    case 15:
      return (double) factor.interface();
    case 16:
      return (double) gap_rounds;
    case 17:
      return (double) step_retries;
    case 18:
      return (double) factor.updated_solves();
    default:
      return 0.0;
  }
}

/* ---------------------------------------------------------------------- */

int FixSinterOverdamped::pack_forward_comm(int n, int *list, double *buf, int /*pbc_flag*/,
                                           int * /*pbc*/)
{
  const int stride = comm_stride();
  const double *base = comm_base();
  int m = 0;
  for (int i = 0; i < n; i++) {
    const double *a = base + (size_t) list[i] * stride;
    for (int k = 0; k < stride; k++) buf[m++] = a[k];
  }
  return m;
}

void FixSinterOverdamped::unpack_forward_comm(int n, int first, double *buf)
{
  const int stride = comm_stride();
  double *a = comm_base() + (size_t) first * stride;
  for (int m = 0; m < n * stride; m++) a[m] = buf[m];
}

int FixSinterOverdamped::pack_reverse_comm(int n, int first, double *buf)
{
  const int stride = comm_stride();
  const double *a = comm_base() + (size_t) first * stride;
  for (int m = 0; m < n * stride; m++) buf[m] = a[m];
  return n * stride;
}

// (ghost contributions are summed; ghost labels: the smaller one wins)
void FixSinterOverdamped::unpack_reverse_comm(int n, int *list, double *buf)
{
  const int stride = comm_stride();
  double *base = comm_base();
  int m = 0;
  for (int i = 0; i < n; i++) {
    double *a = base + (size_t) list[i] * stride;
    for (int k = 0; k < stride; k++, m++)
      a[k] = commflag == COMM_LABEL ? std::min(a[k], buf[m]) : a[k] + buf[m];
  }
}

/* ----------------------------------------------------------------------
   what the comm callbacks move: the labels (1 per atom), a per-atom array
   of NVEC (contiguous, as memory->grow allocates it), a CG vector (ndof
   per atom) or one value per atom (COMM_ONE, in comm_vec)
------------------------------------------------------------------------- */

int FixSinterOverdamped::comm_stride() const
{
  if (commflag == COMM_LABEL || commflag == COMM_ONE) return 1;
  return commflag == COMM_ALL ? NVEC : ndof;
}

double *FixSinterOverdamped::comm_base()
{
  if (commflag == COMM_LABEL) return clusters.label();
  return commflag == COMM_ALL ? comm_array[0] : comm_vec;
}

/* ---------------------------------------------------------------------- */

double FixSinterOverdamped::memory_usage()
{
  return (double) nmax * ((steps.set.young > 0.0 ? 3 : 2) * NVEC + 1) * sizeof(double) +
      (double) atom->nmax * NPREV * sizeof(double) + unknowns.memory_usage() + op.memory_usage() +
      (double) youngs.capacity() * sizeof(Young) +
      (double) (pass_start.capacity() + step_start.capacity() + instant.start.capacity()) *
      sizeof(double) +
      clusters.memory_usage();
}
