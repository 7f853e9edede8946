/* ----------------------------------------------------------------------
   sinternet: fix sinter/overdamped, the inertia-free integrator of the
   Coble sintering law (used instead of fix nve/sphere).

   fix ID group sinter/overdamped keyword value ...
     tol T        relative residual at which CG stops (default 1e-6)
     maxiter N    CG iterations allowed per step (default 2000)
     adaptive A   the fix chooses the time step: no overlap (or closing gap)
                  changes by more than A times itself per step (default: off,
                  fixed 'timestep'); the next four only matter when adaptive
     hfloor H     overlaps below H R_p count as H R_p in that rule
                  (default 3e-4: new necks move by at most A H R_p per step
                  instead of forcing ever smaller steps; keep it below the
                  smallest neck of interest: with 1e-3, the initial necks of
                  the benchmark packings (1e-3 R), random50 to 5000 s is 4x
                  less accurate, and with 3e-3 and more contact events go
                  either way)
     gaps land|floor  how closing gaps limit the step: land (default) lets a
                  gap close within one step and shortens the step that would
                  overshoot so that it lands on the contact with the overlap
                  0.1 A hfloor R_p (the new neck starts that much late over
                  the closing speed, a few s for copper); floor: a gap changes by at most A max(gap,
                  hfloor R_p) per step (geometric approach, many more steps)
     growth G     the step grows by at most a factor G per step (default 1.2;
                  after a contact event the step regrows at this rate, so with
                  adaptive 0.3 and growth 1.5 (AB2 is stable on the Coble growth
                  up to a relative change 1 / (1 + growth) per step) the paper's
                  layer takes 40 % of the steps of adaptive 0.1 and growth 1.2
                  at no measurable cost in accuracy: workflows/bench_overdamped.py)
     dtmin D      lower bound of the step (default 0)
     dtmax D      upper bound of the step (default none)
     order 1|2    1: explicit Euler x += V dt; 2 (default): second-order
                  Adams-Bashforth with the velocities of the last two steps,
                  x += dt ((1 + r/2) V_n - r/2 V_n-1), r = dt_n / dt_n-1 (Euler
                  on the first step and for atoms without a previous velocity; and
                  on a step after which some atom's velocity changed by more than
                  itself and the AB2 correction would move it by more than the
                  landing overlap, e.g. the first instants of a new neck, where the
                  extrapolation can move a pair backwards: it opened new contacts
                  again step after step with coarse step controls)
     stoptime T   the adaptive step never passes the simulated time T: the
                  step that would is shortened to land on it (default: none)
     landevery T  the adaptive step lands on every multiple of the time T as
                  well (e.g. the output interval, so that 'dump_modify
                  every/time T' writes frames at exactly those times; default:
                  none).  A step that would stop just short of such a time is
                  split into two equal halves instead of leaving a sliver
     precond P    globalmass (default): the inverse mass matrix (m, I = inertia
                  m R^2): CG increments exactly mass-orthogonal to every
                  mechanism, as in the limit of explicit DEM; mass: per
                  particle, its mass matrix times one factor (trace of its
                  diagonal of C over the trace of its masses; about half the
                  iterations, exact for single-particle mechanisms only);
                  jacobi: the diagonal of C
     inertia I    moment of inertia factor I m R^2 used for the angular-momentum
                  projection (default 0.4, as fix nve/sphere; 0.5 for discs)

   Method.  Real inertia is negligible in sintering (m/c ~ 1e-15 s), so on
   every particle the forces and torques of Eq. (1) balance.  The pair force
   is linear in the velocities, F(V) = F_s - C V with C the symmetric positive
   semi-definite viscous matrix of all contacts (normal c_n n n^T, tangential
   c_t with the lever arms l_i, l_j: SinterLaw::viscous_forces is its action).
   At the end of every step (final_integrate, after the pair and all other
   fixes computed f and torque with the old velocities V0 at the new
   positions) the fix solves

       C dV = f        (f, torque: the force arrays as computed, so external
                        velocity-independent forces are balanced too)

   with a preconditioned conjugate-gradient method (the inverse mass matrix
   by default, see precond and the mechanisms below) that is matrix-free
   over the contacts of the pair's neighbor list, parallel over MPI ranks
   (forward comm of the search direction to ghosts, reverse comm of ghost
   contributions with newton on, MPI_Allreduce of the dot products; for
   tol >= 1e-9 in the Chronopoulos-Gear form, one global sum per iteration,
   which on few ranks is what an iteration's time is mostly spent on; the
   pipelined CG of Ghysels and Vanroose, which hides that sum behind the next
   product with a non-blocking MPI_Iallreduce, was measured slower on 2 ranks
   here, 0.24 s against 0.19 s for the paper's layer to 1e5 s: more vector work,
   and MPICH does not progress the sum in the background).  The
   warm start V0 is the previous step's solution, so f is the residual of the
   warm start.  (An extrapolated warm start, V_n + dt/dt_n-1 (V_n - V_n-1),
   halves the iterations but extrapolates the velocities along mechanisms,
   which CG leaves as they start: on the paper's layer it made the error four
   times larger, so it is not offered.)  V = V0 + dV is stored in v and omega; f and torque are replaced
   by the true final residual (what the pair computes with V, to the solver
   tolerance, i.e. ~0), so dumps, computes (pair/local) and thermo at that
   step see consistent positions, velocities and balanced forces.  At the
   start of the next step (initial_integrate) the positions advance with V
   (order 2: Adams-Bashforth 2, order 1: explicit Euler).  AB2 is stable for
   the Coble growth dh/dt ~ 1/h^2 for adaptive < 0.5 and its error falls as
   adaptive^2 (Euler: adaptive / 3 relative on h for two particles).
   The same solve runs in setup(), so step 0 is balanced too.

   Convergence: ||r||_w <= tol * sqrt(sum over contacts F_s^2), the norm over
   forces and torques/R_i (force units), i.e. the residual force relative to
   the sintering forces of the contacts.  It is checked on the true residual
   f - C dV.  Non-convergence within maxiter, a breakdown (an inconsistent
   system: a net external force on a free cluster) or a NaN stop the run with
   error->all: never a silent wrong step.

   Singular modes of C and how they are handled:
   - Isolated particles (no contacts): their rows of C are zero (and so is
     their force).  Every velocity component whose diagonal is zero is frozen:
     excluded from the solve and set to 0.  Atoms outside the fix group are
     frozen with their current velocity (a wall).
   - eta = 0: no tangential term, the omega rows are zero: frozen, omega = 0,
     by the same rule.
   - Mechanisms: velocities that change no contact rate (a disc hanging on
     one neck rolls on it without resistance, a chain of discs hinges; with
     eta = 0 discs slide freely).  They carry no force, so the balance leaves
     them undetermined.  The limit of the explicit path (m -> 0) fixes them:
     the forces have no component along a null vector z, so the momentum
     z.M V changes only as the null space turns with the geometry, i.e. each
     step's change of V is mass-orthogonal to the null space of the new C.
     The fix does exactly this with the default preconditioner (precond
     globalmass, the inverse mass matrix): CG increments lie in the range of
     M^-1 C, which is mass-orthogonal to the null space, and the warm start
     carries the previous step's velocities.  Measured on a free three-disc
     chain (tests/test_overdamped.py): the hinge ends where explicit DEM goes
     as m -> 0 (to 1e-6 R).  'precond mass' (each particle's mass matrix
     times its own factor, fewer iterations) is exact only for mechanisms of
     single particles: on that chain it is off by 4e-4 R, and on the paper's
     layer by 1.8 % RMS at 1e5 s.  With 'precond jacobi' a hinge of two
     dangling discs opens instead of closing.
   - Rigid-body motions of every free cluster (translations, and rotations
     with omega = the cluster's angular velocity: the lever arms sum to r, so
     these are exact null vectors).  The right-hand side is consistent (the
     sintering forces are internal, central and balanced), so CG converges in
     the range of C; the null-space part is then fixed physically: the limit
     of the explicit path conserves momentum and angular momentum, so after
     the solve every cluster (found by label propagation over the contacts,
     across ranks) gets zero total momentum and, unless the domain is periodic
     in the plane of motion, zero angular momentum (sum m d x v + I omega).
     Clusters touching an atom outside the group are anchored and left as
     solved.  This only changes velocities along exact null vectors: the
     forces stay balanced.
   - New contacts (a -> 0 makes c_n, c_t -> 0, so the particle would jump):
     the pair style's 'amin' option regularises the viscous coefficients with
     a minimum neck radius amin R_p, identically for the explicit path.  The
     sintering force stays exact and balanced; only the first instants of a
     contact (h < amin^2 R_p / 2) run slower than the singular Coble law.
     With amin = 0.01 (the workflows' default) this shifts the contact's clock
     by a few 0.01 s for copper at 1300 K: measured against the singular
     closed form, h is within 1e-3 after 10 s and 2e-4 after 100 s (integration
     error included; tests/test_overdamped.py).

   Time step (adaptive): after the solve, dt = min over contacts of
   A max(|h|, hfloor R_p) / |dh/dt| (the relative-change rule keeps AB2
   stable and accurate on the Coble growth dh/dt ~ 1/h^2), limited by growth,
   dtmin, dtmax.  Closing gaps are events, not stiff: with 'gaps land' a step
   that would carry a gap past contact is shortened to land on the contact
   with the overlap 0.1 A hfloor R_p, so a gap closes in one step and the new neck
   then grows under the overlap rule (with 'gaps floor' gaps follow the
   overlap rule, max(gap, hfloor R_p), and approach contact geometrically).
   No particle moves more than a quarter of the neighbor skin in a step, so
   no pair outside the neighbor list can come into contact unseen.  update->dt is changed as fix dt/reset does (update_time(), then
   the pair, fixes and output are told), so the 'time' thermo keyword and
   dumps by time stay right; restart files carry dt and the elapsed time
   (the previous velocities of AB2 are not stored: after read_restart the
   first step is an Euler step).

   Thermo: f_ID = iterations of the last solve; f_ID[1] iterations, [2] final
   relative residual, [3] current dt, [4] contacts, [5] cumulative iterations,
   [6] free clusters of >= 2 particles, [7] what limited the step (0 growth,
   dtmax, dtmin or stoptime; 1 a growing overlap; 2 a shrinking overlap; 3 a
   closing gap; 4 the skin displacement limit), [8] that pair's h / R_p
   (negative: a gap).

   This file is part of sinternet, distributed under the GNU General Public
   License version 2 or later (see LICENSE).
------------------------------------------------------------------------- */

#include "fix_sinter_overdamped.h"

#include "atom.h"
#include "comm.h"
#include "domain.h"
#include "error.h"
#include "force.h"
#include "memory.h"
#include "modify.h"
#include "neigh_list.h"
#include "neighbor.h"
#include "output.h"
#include "pair_sinter_coble.h"
#include "update.h"
#include "utils.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>

using namespace LAMMPS_NS;
using namespace FixConst;

namespace {
enum { COMM_VEC, COMM_ALL, COMM_LABEL };
enum { PC_JACOBI, PC_MASS, PC_GLOBALMASS };
constexpr double INF = std::numeric_limits<double>::infinity();
constexpr int NVEC = 6;
// per-atom history: v of the previous step, and whether it exists
constexpr int NPREV = 4;
}    // namespace

/* ---------------------------------------------------------------------- */

FixSinterOverdamped::FixSinterOverdamped(LAMMPS *lmp, int narg, char **arg) :
    Fix(lmp, narg, arg), pair(nullptr), nmax(0), pdir(nullptr), dinv(nullptr), label(nullptr),
    commflag(COMM_VEC), comm_array(nullptr), comm_vec(nullptr), insetup(false)
{
  tol = 1.0e-6;
  maxiter = 2000;
  adaptive = 0;
  alpha = 0.0;
  hfloor = 3.0e-4;
  growth = 1.2;
  dtmin = 0.0;
  dtmax = INF;
  inertia = 0.4;
  precond = PC_GLOBALMASS;
  order = 2;
  stoptime = -1.0;
  landevery = 0.0;
  gaps_land = 1;

  int iarg = 3;
  while (iarg < narg) {
    const std::string key = arg[iarg];
    if (iarg + 2 > narg)
      error->all(FLERR, "Fix sinter/overdamped: keyword {} needs a value", key);
    const char *val = arg[iarg + 1];
    if (key == "tol") {
      tol = utils::numeric(FLERR, val, false, lmp);
      if (!(tol > 0.0 && tol < 1.0))
        error->all(FLERR, "Fix sinter/overdamped: tol must be in (0, 1), got {}", val);
    } else if (key == "maxiter") {
      maxiter = utils::inumeric(FLERR, val, false, lmp);
      if (maxiter < 1) error->all(FLERR, "Fix sinter/overdamped: maxiter must be >= 1, got {}", val);
    } else if (key == "adaptive") {
      alpha = utils::numeric(FLERR, val, false, lmp);
      if (!(alpha >= 0.0 && alpha < 1.0))
        error->all(FLERR,
                   "Fix sinter/overdamped: adaptive is the maximum relative change of an overlap "
                   "per step and must be in [0, 1) (0 = off), got {}",
                   val);
      adaptive = alpha > 0.0 ? 1 : 0;
    } else if (key == "hfloor") {
      hfloor = utils::numeric(FLERR, val, false, lmp);
      if (!(hfloor > 0.0 && hfloor < 1.0))
        error->all(FLERR, "Fix sinter/overdamped: hfloor (in units of R_p) must be in (0, 1), got {}",
                   val);
    } else if (key == "growth") {
      growth = utils::numeric(FLERR, val, false, lmp);
      if (!(growth > 1.0)) error->all(FLERR, "Fix sinter/overdamped: growth must be > 1, got {}", val);
    } else if (key == "dtmin") {
      dtmin = utils::numeric(FLERR, val, false, lmp);
      if (!(dtmin >= 0.0)) error->all(FLERR, "Fix sinter/overdamped: dtmin must be >= 0, got {}", val);
    } else if (key == "dtmax") {
      dtmax = utils::numeric(FLERR, val, false, lmp);
      if (!(dtmax > 0.0)) error->all(FLERR, "Fix sinter/overdamped: dtmax must be > 0, got {}", val);
    } else if (key == "precond") {
      if (strcmp(val, "mass") == 0)
        precond = PC_MASS;
      else if (strcmp(val, "globalmass") == 0)
        precond = PC_GLOBALMASS;
      else if (strcmp(val, "jacobi") == 0)
        precond = PC_JACOBI;
      else
        error->all(FLERR,
                   "Fix sinter/overdamped: precond must be mass, globalmass or jacobi, got {}", val);
    } else if (key == "stoptime") {
      stoptime = utils::numeric(FLERR, val, false, lmp);
    } else if (key == "landevery") {
      landevery = utils::numeric(FLERR, val, false, lmp);
      if (!(landevery > 0.0))
        error->all(FLERR, "Fix sinter/overdamped: landevery must be a time > 0, got {}", val);
    } else if (key == "order") {
      order = utils::inumeric(FLERR, val, false, lmp);
      if (order != 1 && order != 2)
        error->all(FLERR, "Fix sinter/overdamped: order must be 1 or 2, got {}", val);
    } else if (key == "gaps") {
      if (strcmp(val, "land") == 0)
        gaps_land = 1;
      else if (strcmp(val, "floor") == 0)
        gaps_land = 0;
      else
        error->all(FLERR, "Fix sinter/overdamped: gaps must be land or floor, got {}", val);
    } else if (key == "inertia") {
      inertia = utils::numeric(FLERR, val, false, lmp);
      if (!(inertia > 0.0))
        error->all(FLERR, "Fix sinter/overdamped: inertia must be > 0, got {}", val);
    } else {
      error->all(FLERR,
                 "Fix sinter/overdamped: unknown keyword '{}' (expected tol, maxiter, adaptive, "
                 "hfloor, gaps, growth, dtmin, dtmax, stoptime, landevery, order, precond, inertia)",
                 key);
    }
    iarg += 2;
  }
  if (dtmin > dtmax)
    error->all(FLERR, "Fix sinter/overdamped: dtmin {} is larger than dtmax {}", dtmin, dtmax);

  time_integrate = 1;
  scalar_flag = 1;
  vector_flag = 1;
  size_vector = 8;
  global_freq = 1;
  extscalar = 0;
  extvector = 0;
  comm_forward = NVEC;
  comm_reverse = NVEC;
  dynamic_group_allow = 0;
  create_attribute = 1;
  maxexchange = NPREV;

  vprev = nullptr;
  dtprev = 0.0;
  FixSinterOverdamped::grow_arrays(atom->nmax);
  atom->add_callback(Atom::GROW);
  for (int i = 0; i < atom->nlocal; i++) set_arrays(i);

  last_iter = 0;
  last_residual = 0.0;
  total_iter = 0;
  ncontacts = nclusters = 0.0;
  contact_checksum = -1.0;
  relabel = true;
  nclus = 0;
  last_bnorm = 0.0;
  ndof = 0;
  limit_rule = 0;
  limit_h = 0.0;
}

/* ---------------------------------------------------------------------- */

FixSinterOverdamped::~FixSinterOverdamped()
{
  if (modify->get_fix_by_id(id)) atom->delete_callback(id, Atom::GROW);
  memory->destroy(vprev);
  memory->destroy(pdir);
  memory->destroy(dinv);
  memory->destroy(label);
}

/* ---------------------------------------------------------------------- */

int FixSinterOverdamped::setmask()
{
  return INITIAL_INTEGRATE | FINAL_INTEGRATE;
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

  // active velocity components: 2d moves in the plane and spins about z
  if (domain->dimension == 2) {
    ndof = 3;
    dofs[0] = 0;
    dofs[1] = 1;
    dofs[2] = 5;
  } else {
    ndof = 6;
    for (int d = 0; d < 6; d++) dofs[d] = d;
  }
}

/* ---------------------------------------------------------------------- */

void FixSinterOverdamped::setup(int /*vflag*/)
{
  insetup = true;
  solve();
  if (adaptive) choose_dt();
  insetup = false;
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
  if (ab2) {
    // AB2 extrapolates the velocity linearly over the step; where it changed by more than
    // itself since the last step (a new neck, whose motion stops within a few steps) the
    // correction -r/2 dt (V_n - V_n-1) can outweigh dt V_n and move the pair backwards: it
    // opened new contacts that then landed again, step after step.  A step on which that
    // correction moves some atom by more than the landing overlap 0.1 A hfloor R is explicit
    // Euler (velocities passing smoothly through zero move atoms by far less).
    const double *radius = atom->radius;
    int jump = 0;
    for (int i = 0; i < nlocal && !jump; i++) {
      if (!(mask[i] & groupbit) || vprev[i][NPREV - 1] == 0.0) continue;
      double d2 = 0.0, v2 = 0.0;
      for (int k = 0; k < 3; k++) {
        const double d = v[i][k] - vprev[i][k];
        d2 += d * d;
        v2 += v[i][k] * v[i][k];
      }
      const double shift = 0.5 * r * dt * std::sqrt(d2);
      if (d2 > v2 && shift > 0.1 * alpha * hfloor * radius[i]) jump = 1;
    }
    int any = 0;
    MPI_Allreduce(&jump, &any, 1, MPI_INT, MPI_MAX, world);
    if (any) ab2 = false;
  }
  const double c1 = 1.0 + 0.5 * r, c0 = -0.5 * r;
  for (int i = 0; i < nlocal; i++) {
    if (!(mask[i] & groupbit)) continue;
    if (ab2 && vprev[i][NPREV - 1] != 0.0) {
      for (int k = 0; k < 3; k++) x[i][k] += dt * (c1 * v[i][k] + c0 * vprev[i][k]);
    } else {
      for (int k = 0; k < 3; k++) x[i][k] += dt * v[i][k];
    }
    for (int k = 0; k < 3; k++) vprev[i][k] = v[i][k];
    vprev[i][NPREV - 1] = 1.0;
  }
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
  solve();
  if (adaptive) choose_dt();
}

/* ---------------------------------------------------------------------- */

void FixSinterOverdamped::grow()
{
  if (atom->nmax <= nmax) return;
  nmax = atom->nmax;
  memory->grow(pdir, nmax, NVEC, "sinter/overdamped:pdir");
  memory->grow(dinv, nmax, NVEC, "sinter/overdamped:dinv");
  memory->grow(label, nmax, "sinter/overdamped:label");
}

/* ----------------------------------------------------------------------
   contacts (and, for the step control, near pairs) from the pair's list
------------------------------------------------------------------------- */

void FixSinterOverdamped::build_links()
{
  links.clear();
  links2d.clear();
  gaps.clear();
  NeighList *list = pair->neighbor_list();
  if (!list) error->all(FLERR, "Fix sinter/overdamped: the pair style has no neighbor list yet");
  double **x = atom->x;
  const double *radius = atom->radius;
  const int *type = atom->type;
  const int nlocal = atom->nlocal;
  const double amin = pair->neck_min();
  const int inum = list->inum;
  const int *ilist = list->ilist;
  const int *numneigh = list->numneigh;
  int **firstneigh = list->firstneigh;

  double count = 0.0, checksum = 0.0;
  for (int ii = 0; ii < inum; ii++) {
    const int i = ilist[ii];
    const int *jlist = firstneigh[i];
    for (int jj = 0; jj < numneigh[i]; jj++) {
      const int j = jlist[jj] & NEIGHMASK;
      const double del[3] = {x[i][0] - x[j][0], x[i][1] - x[j][1], x[i][2] - x[j][2]};
      const double rsq = del[0] * del[0] + del[1] * del[1] + del[2] * del[2];
      if (rsq == 0.0) continue;
      const double radsum = radius[i] + radius[j];
      const double r = std::sqrt(rsq);
      if (rsq < radsum * radsum) {
        Link l;
        l.i = i;
        l.j = j;
        l.jlocal = j < nlocal;
        SinterLaw::contact(pair->coeffs(type[i], type[j]), del, r, radius[i], radius[j], amin, l.c);
        links.push_back(l);
        count += (force->newton_pair || l.jlocal) ? 1.0 : 0.5;
        {
          const tagint ta = std::min(atom->tag[i], atom->tag[j]);
          const tagint tb = std::max(atom->tag[i], atom->tag[j]);
          const double hsh = (double) ((ta * 1000003 + tb) % 1048573);
          checksum += ((force->newton_pair || l.jlocal) ? 1.0 : 0.5) * hsh;
        }
      } else if (adaptive) {
        Gap g;
        g.i = i;
        g.j = j;
        for (int k = 0; k < 3; k++) g.n[k] = del[k] / r;
        g.gap = r - radsum;
        g.Rp = 2.0 * radius[i] * radius[j] / radsum;
        gaps.push_back(g);
      }
    }
  }
  // the contact count and a checksum of the contacting ID pairs: a change means that the
  // clusters must be relabelled
  const double loc[2] = {count, checksum};
  double glob[2];
  MPI_Allreduce(loc, glob, 2, MPI_DOUBLE, MPI_SUM, world);
  if (glob[0] != ncontacts || glob[1] != contact_checksum) relabel = true;
  ncontacts = glob[0];
  contact_checksum = glob[1];

  // the compact copy for the 2d product (j's share goes to the scratch slot nall if dropped)
  if (domain->dimension == 2) {
    const int nall = nlocal + atom->nghost;
    links2d.resize(links.size());
    for (size_t k = 0; k < links.size(); k++) {
      const Link &l = links[k];
      Link2d &q = links2d[k];
      q.oi = ndof * l.i;
      q.oj = ndof * l.j;
      q.ojw = ndof * ((force->newton_pair || l.jlocal) ? l.j : nall);
      q.unused = 0;
      q.n = v2d{l.c.n[0], l.c.n[1]};
      q.c = v2d{l.c.cn, l.c.ct};
      q.l = v2d{l.c.li, l.c.lj};
    }
  }
}

/* ----------------------------------------------------------------------
   out = C in on owned atoms.  in, out: CG vectors (ndof entries per atom);
   in is given on the owned atoms (its ghost entries are filled here), out
   holds nall + 1 atoms (ghosts: summed and sent back with newton on; the
   last one is the scratch slot of the dropped shares)
------------------------------------------------------------------------- */

void FixSinterOverdamped::apply(double *in, double *out)
{
  const int nlocal = atom->nlocal;
  const int nall = nlocal + atom->nghost;
  const int newton = force->newton_pair;

  commflag = COMM_VEC;
  comm_vec = in;
  comm->forward_comm(this, ndof);
  // clear only what is summed into: the owned atoms, the ghosts with newton on, the scratch
  if (newton) {
    std::fill(out, out + (size_t) (nall + 1) * ndof, 0.0);
  } else {
    std::fill(out, out + (size_t) nlocal * ndof, 0.0);
    std::fill(out + (size_t) nall * ndof, out + (size_t) (nall + 1) * ndof, 0.0);
  }

  if (domain->dimension == 2) {
    // in the plane each contact acts as c_n g_n g_n^T + c_t g_t g_t^T on (v_i, w_i, v_j, w_j)
    // with g_n = (n, 0, -n, 0), g_t = (t, -l_i, -t, -l_j), t = (-n_y, n_x): SinterLaw's
    // viscous_forces written out for discs (tests compare the solve with a direct one).
    // Entries per atom: v_x, v_y, omega_z; the x, y parts are handled as pairs (v2d, GCC/Clang
    // vector extensions).  j's share goes to the offset ojw (the scratch slot when it is
    // dropped), so the loop has no branch.  (The same operations in the same order as the
    // scalar form fn = c_n (dx n_x + dy n_y), ft = c_t (n_x dy - n_y dx - l_i w_i - l_j w_j),
    // F = fn n + ft t, torques -l_i ft, -l_j ft.)
    auto load2 = [](const double *a) {
      v2d r;
      std::memcpy(&r, a, sizeof r);
      return r;
    };
    auto store2 = [](double *a, v2d r) { std::memcpy(a, &r, sizeof r); };
    const Link2d *const L = links2d.data();
    const int nl = (int) links2d.size();
    for (int k = 0; k < nl; k++) {
      const Link2d l = L[k];    // (a local copy: the stores below cannot alias it)
      const double *vi = in + l.oi, *vj = in + l.oj;
      const v2d d = load2(vi) - load2(vj);    // (dx, dy)
      const v2d t = {-l.n[1], l.n[0]};
      const v2d dn2 = d * l.n, dt2 = d * t;
      const double fn = l.c[0] * (dn2[0] + dn2[1]);
      const double ft = l.c[1] * (dt2[0] + dt2[1] - l.l[0] * vi[2] - l.l[1] * vj[2]);
      const v2d F = fn * l.n + ft * t;
      const v2d tq = ft * l.l;    // (l_i ft, l_j ft)
      double *oi = out + l.oi, *oj = out + l.ojw;
      store2(oi, load2(oi) + F);
      oi[2] -= tq[0];
      store2(oj, load2(oj) - F);
      oj[2] -= tq[1];
    }
  } else {
    // 3d: entries v (3), omega (3) per atom
    double fi[3], ti[3], tj[3];
    for (const Link &l : links) {
      const double *vi = in + NVEC * l.i, *vj = in + NVEC * l.j;
      SinterLaw::viscous_forces(l.c, vi, vj, vi + 3, vj + 3, fi, ti, tj);
      // C V = - (viscous forces and torques)
      double *oi = out + NVEC * l.i;
      for (int k = 0; k < 3; k++) {
        oi[k] -= fi[k];
        oi[3 + k] -= ti[k];
      }
      if (newton || l.jlocal) {
        double *oj = out + NVEC * l.j;
        for (int k = 0; k < 3; k++) {
          oj[k] += fi[k];
          oj[3 + k] -= tj[k];
        }
      }
    }
  }
  if (newton) {
    commflag = COMM_VEC;
    comm_vec = out;
    comm->reverse_comm(this, ndof);
  }
  // (frozen components of out are not read: their weight and preconditioner are 0)
}

/* ---------------------------------------------------------------------- */

void FixSinterOverdamped::forward(double **a, int mode)
{
  commflag = mode;
  comm_array = a;
  comm->forward_comm(this, mode == COMM_ALL ? NVEC : ndof);
}

/* ----------------------------------------------------------------------
   the inertia-free solve C dV = f, V = V0 + dV
------------------------------------------------------------------------- */

void FixSinterOverdamped::solve()
{
  grow();
  build_links();

  const int nlocal = atom->nlocal;
  const int nall = nlocal + atom->nghost;
  const int *mask = atom->mask;
  double **v = atom->v;
  double **omega = atom->omega;
  double **f = atom->f;
  double **torque = atom->torque;

  // the diagonal collects ghost contributions and is cleared everywhere
  for (int i = 0; i < nall; i++)
    for (int d = 0; d < NVEC; d++) dinv[i][d] = 0.0;

  // Jacobi diagonal and the scale of the right-hand side
  const int newton = force->newton_pair;
  double fs2 = 0.0;
  double dv[3], dwi[3], dwj[3];
  for (const Link &l : links) {
    SinterLaw::viscous_diagonal(l.c, dv, dwi, dwj);
    for (int k = 0; k < 3; k++) {
      dinv[l.i][k] += dv[k];
      dinv[l.i][3 + k] += dwi[k];
    }
    if (newton || l.jlocal) {
      for (int k = 0; k < 3; k++) {
        dinv[l.j][k] += dv[k];
        dinv[l.j][3 + k] += dwj[k];
      }
    }
    fs2 += l.c.Fs * l.c.Fs * ((newton || l.jlocal) ? 1.0 : 0.5);
  }
  if (newton) {
    commflag = COMM_ALL;
    comm_array = dinv;
    comm->reverse_comm(this, NVEC);
  }
  double bnorm2;
  MPI_Allreduce(&fs2, &bnorm2, 1, MPI_DOUBLE, MPI_SUM, world);
  const double bnorm = std::sqrt(bnorm2);
  last_bnorm = bnorm;

  // preconditioner: by default the inverse mass matrix (globalmass: CG increments exactly
  // mass-orthogonal to every mechanism), or each particle's mass matrix scaled by its own
  // factor (mass: exact for mechanisms of single particles), or the diagonal of C (jacobi)
  const double *rmass = atom->rmass;
  const double *radius = atom->radius;
  for (int i = 0; i < nlocal; i++) {
    const bool ingroup = mask[i] & groupbit;
    const double mi[2] = {rmass[i], inertia * rmass[i] * radius[i] * radius[i]};
    double sdiag = 0.0, smass = 0.0;
    bool live[NVEC];
    for (int d = 0; d < NVEC; d++) {
      bool active = false;
      for (int k = 0; k < ndof; k++)
        if (dofs[k] == d) active = true;
      live[d] = ingroup && active && dinv[i][d] > 0.0;
      if (live[d]) {
        sdiag += dinv[i][d];
        smass += mi[d / 3];
      }
    }
    for (int d = 0; d < NVEC; d++) {
      if (!live[d]) {
        dinv[i][d] = 0.0;
        continue;
      }
      // (CG does not change when the preconditioner is scaled by one number: globalmass is
      // the inverse mass matrix itself)
      if (precond == PC_GLOBALMASS)
        dinv[i][d] = 1.0 / mi[d / 3];
      else if (precond == PC_MASS)
        dinv[i][d] = smass / (sdiag * mi[d / 3]);
      else
        dinv[i][d] = 1.0 / dinv[i][d];
    }
  }

  // preconditioned CG on C x = b (f, torque), from x = 0 (the warm start is V0), over the
  // unknowns: the live components of the owned atoms.  The CG vectors hold every active
  // component of every atom (entry i ndof + k: component dofs[k] of atom i); a frozen one
  // (dinv 0) has preconditioner and weight 0, so x, u, p stay 0 there (the same iterates as
  // CG on the live components alone; r and s there carry the forces on the frozen components,
  // never read)
  const int nact = nlocal * ndof;
  const size_t nvec_all = (size_t) nall * ndof;
  cg_x.assign(nvec_all, 0.0);    // (ghost entries: filled by forward comm before they are read)
  cg_u.assign(nvec_all, 0.0);
  cg_w.assign(nvec_all + ndof, 0.0);
  cg_r.resize(nact);
  cg_p.resize(nact);
  cg_s.resize(nact);
  cg_z.resize(nact);
  cg_wt.resize(nact);
  cg_b.resize(nact);
  for (int i = 0; i < nlocal; i++) {
    const double w = 1.0 / (radius[i] * radius[i]);
    for (int k = 0; k < ndof; k++) {
      const int m = dofs[k], o = i * ndof + k;
      const bool live = dinv[i][m] != 0.0;
      cg_z[o] = dinv[i][m];
      cg_wt[o] = live ? (m < 3 ? 1.0 : w) : 0.0;
      cg_b[o] = live ? (m < 3 ? f[i][m] : torque[i][m - 3]) : 0.0;
      cg_r[o] = cg_b[o];
    }
  }
  // plain local pointers and restrict: the loops below stay in registers and vectorise (the
  // reductions with '#pragma omp simd', -fopenmp-simd: partial sums in the SIMD lanes, so
  // the dot products differ from sequential sums by round-off only)
  double *__restrict const X = cg_x.data();
  double *__restrict const R = cg_r.data();
  double *__restrict const U = cg_u.data();
  double *__restrict const W = cg_w.data();
  double *__restrict const P = cg_p.data();
  double *__restrict const S = cg_s.data();
  const double *__restrict const Z = cg_z.data();
  const double *__restrict const Wt = cg_wt.data();
  const double *__restrict const B = cg_b.data();
  // the weighted residual norm^2 (forces and torques / R_i, force units), summed globally
  auto allsum = [this](double local) {
    double global;
    MPI_Allreduce(&local, &global, 1, MPI_DOUBLE, MPI_SUM, world);
    return global;
  };
  auto residual_norm2 = [=]() {
    double sum = 0.0;
#pragma omp simd reduction(+ : sum)
    for (int k = 0; k < nact; k++) sum += Wt[k] * R[k] * R[k];
    return allsum(sum);
  };
  double rn2 = residual_norm2();
  if (!std::isfinite(rn2) || !std::isfinite(bnorm))
    error->all(FLERR, "Fix sinter/overdamped: NaN or infinite force at step {}", update->ntimestep);
  const double target = tol * bnorm;
  int iter = 0;
  bool converged = std::sqrt(rn2) <= target;

  // The first pass is Chronopoulos-Gear CG: the same iterates as preconditioned CG, with the
  // recurrence s = C p carried along, so that each iteration needs one product C u and one
  // global sum (of r.u, u.C u and the residual norm) instead of two.  Its recursive residual
  // drifts further from the true one and can stall at tight tolerances: below tol 1e-9, and
  // for the restarts when the true residual misses the target, the solve is classic CG,
  // whose attainable accuracy is better.
  bool pipelined = tol >= 1.0e-9;
  auto stop_if_nan = [this](double value) {
    if (!std::isfinite(value))
      error->all(FLERR, "Fix sinter/overdamped: NaN in the solve at step {}", update->ntimestep);
  };
  auto stop_if_breakdown = [this](double pcp) {
    if (!(pcp > 0.0))
      error->all(FLERR,
                 "Fix sinter/overdamped: CG breakdown at step {} (p.Cp = {:.3g}): the forces are "
                 "not in the range of the viscous matrix, e.g. a net external force on a free "
                 "cluster or on a particle without contacts",
                 update->ntimestep, pcp);
  };
  while (!converged) {
    // (re)start from the current residual
    double gamma_old = 0.0, alpha_old = 0.0;
    bool first = true, inner_converged = false;
    if (pipelined) {
      // u = M^-1 r and the two sums that need only r and u: r.W r and r.u
      double s0 = 0.0, s1 = 0.0;
#pragma omp simd reduction(+ : s0, s1)
      for (int k = 0; k < nact; k++) {
        P[k] = S[k] = 0.0;
        const double r = R[k], u = Z[k] * r;
        U[k] = u;
        s0 += Wt[k] * r * r;
        s1 += r * u;
      }
      while (true) {
        apply(U, W);    // w = C u
        double s2 = 0.0;
#pragma omp simd reduction(+ : s2)
        for (int k = 0; k < nact; k++) s2 += W[k] * U[k];
        double local[3] = {s0, s1, s2}, global[3];
        MPI_Allreduce(local, global, 3, MPI_DOUBLE, MPI_SUM, world);
        rn2 = global[0];
        const double gamma = global[1], delta = global[2];
        stop_if_nan(rn2);
        stop_if_nan(delta);
        if (std::sqrt(rn2) <= target) {
          inner_converged = true;
          break;
        }
        if (iter >= maxiter) break;
        iter++;
        const double beta = first ? 0.0 : gamma / gamma_old;
        const double eta = first ? delta : delta - beta * gamma / alpha_old;
        stop_if_breakdown(eta);
        stop_if_breakdown(gamma);
        const double alpha = gamma / eta;
        // one pass: p = u + beta p, s = w + beta s, x += alpha p, r -= alpha s, and already
        // the next u = M^-1 r with its sums r.W r and r.u
        s0 = s1 = 0.0;
#pragma omp simd reduction(+ : s0, s1)
        for (int k = 0; k < nact; k++) {
          const double p = U[k] + beta * P[k];
          const double s = W[k] + beta * S[k];
          P[k] = p;
          S[k] = s;
          X[k] += alpha * p;
          const double r = R[k] - alpha * s, u = Z[k] * r;
          R[k] = r;
          U[k] = u;
          s0 += Wt[k] * r * r;
          s1 += r * u;
        }
        gamma_old = gamma;
        alpha_old = alpha;
        first = false;
      }
    }
    if (!pipelined) {
      // classic preconditioned CG (two global sums per iteration); the direction p lives in
      // U, the vector apply() reads at ghosts
      double rz = 0.0;
      {
        double sum = 0.0;
#pragma omp simd reduction(+ : sum)
        for (int k = 0; k < nact; k++) {
          U[k] = Z[k] * R[k];
          sum += R[k] * U[k];
        }
        rz = allsum(sum);
      }
      while (iter < maxiter) {
        iter++;
        apply(U, W);
        double sum = 0.0;
#pragma omp simd reduction(+ : sum)
        for (int k = 0; k < nact; k++) sum += U[k] * W[k];
        const double pq = allsum(sum);
        stop_if_nan(pq);
        stop_if_breakdown(pq);
        const double a = rz / pq;
        double s0 = 0.0, s1 = 0.0;
#pragma omp simd reduction(+ : s0, s1)
        for (int k = 0; k < nact; k++) {
          X[k] += a * U[k];
          const double r = R[k] - a * W[k];
          R[k] = r;
          s0 += Wt[k] * r * r;
          s1 += Z[k] * r * r;
        }
        double local[2] = {s0, s1}, global[2];
        MPI_Allreduce(local, global, 2, MPI_DOUBLE, MPI_SUM, world);
        rn2 = global[0];
        stop_if_nan(rn2);
        if (std::sqrt(rn2) <= target) {
          inner_converged = true;
          break;
        }
        const double beta = global[1] / rz;
        rz = global[1];
#pragma omp simd
        for (int k = 0; k < nact; k++) U[k] = Z[k] * R[k] + beta * U[k];
      }
    }
    pipelined = false;
    // the true residual f - C x decides (the recursive one drifts)
    apply(X, W);
#pragma omp simd
    for (int k = 0; k < nact; k++) R[k] = Wt[k] != 0.0 ? B[k] - W[k] : 0.0;
    rn2 = residual_norm2();
    converged = std::sqrt(rn2) <= target;
    if (!converged && (iter >= maxiter || !inner_converged))
      error->all(FLERR,
                 "Fix sinter/overdamped: CG did not converge at step {}: relative residual {:.3g} "
                 "> tol {:.3g} after {} iterations (raise maxiter or tol)",
                 update->ntimestep, bnorm > 0.0 ? std::sqrt(rn2) / bnorm : std::sqrt(rn2), tol,
                 iter);
  }

  last_iter = iter;
  total_iter += iter;
  last_residual = bnorm > 0.0 ? std::sqrt(rn2) / bnorm : 0.0;

  // V = V0 + dV; frozen components of group atoms are 0; the force arrays
  // become the true residual (what the pair gives with V)
  for (int i = 0; i < nlocal; i++) {
    if (!(mask[i] & groupbit)) continue;
    for (int d = 0; d < NVEC; d++) {
      double *vd = d < 3 ? &v[i][d] : &omega[i][d - 3];
      if (dinv[i][d] == 0.0) {
        *vd = 0.0;
        continue;
      }
      // (a live component is active: its entry in the CG vectors)
      int k = 0;
      while (dofs[k] != d) k++;
      const int o = i * ndof + k;
      *vd += X[o];
      if (d < 3)
        f[i][d] = R[o];
      else
        torque[i][d - 3] = R[o];
    }
  }
  project_clusters();

  // the ghosts take the solved velocities too, and the pair evaluates single() with them:
  // dumps (compute pair/local), computes and the step control all see one velocity field
  for (int i = 0; i < nlocal; i++)
    for (int k = 0; k < 3; k++) {
      pdir[i][k] = v[i][k];
      pdir[i][3 + k] = omega[i][k];
    }
  forward(pdir, COMM_ALL);
  for (int i = nlocal; i < nall; i++)
    for (int k = 0; k < 3; k++) {
      v[i][k] = pdir[i][k];
      omega[i][k] = pdir[i][3 + k];
    }
  pair->cache_velocities();
}

/* ----------------------------------------------------------------------
   cluster labels (smallest atom ID of each contact cluster; 0 for clusters
   touching an atom outside the group), by label propagation over the
   contacts and across ranks; then the global list of clusters of >= 2
   atoms and every owned atom's index in it (-1: none)
------------------------------------------------------------------------- */

void FixSinterOverdamped::label_clusters()
{
  const int nlocal = atom->nlocal;
  const int *mask = atom->mask;
  const tagint *tag = atom->tag;

  for (int i = 0; i < nlocal; i++) label[i] = (mask[i] & groupbit) ? (double) tag[i] : 0.0;
  forward(nullptr, COMM_LABEL);
  std::vector<double> old(nlocal);
  while (true) {
    for (int i = 0; i < nlocal; i++) old[i] = label[i];
    bool changed = true;
    while (changed) {
      changed = false;
      for (const Link &l : links) {
        const double m = std::min(label[l.i], label[l.j]);
        if (label[l.i] != m) {
          label[l.i] = m;
          changed = true;
        }
        if (label[l.j] != m) {
          label[l.j] = m;
          changed = true;
        }
      }
    }
    if (force->newton_pair) {
      commflag = COMM_LABEL;
      comm->reverse_comm(this, 1);
    }
    forward(nullptr, COMM_LABEL);
    int local = 0, any;
    for (int i = 0; i < nlocal; i++)
      if (label[i] != old[i]) local = 1;
    MPI_Allreduce(&local, &any, 1, MPI_INT, MPI_MAX, world);
    if (!any) break;
  }

  // global list of the labels of clusters with >= 2 atoms: local counts per label, gathered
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
  cluster_of.assign(nlocal, -1);
  for (int i = 0; i < nlocal; i++) {
    auto it = index.find(label[i]);
    if (label[i] > 0.0 && it != index.end()) cluster_of[i] = it->second;
  }
  nclusters = nclus;
}

/* ----------------------------------------------------------------------
   zero momentum and angular momentum of every free cluster (null space)
------------------------------------------------------------------------- */

void FixSinterOverdamped::project_clusters()
{
  const int nlocal = atom->nlocal;
  double **v = atom->v;
  double **omega = atom->omega;
  const double *rmass = atom->rmass;
  const double *radius = atom->radius;
  double **x = atom->x;
  const imageint *image = atom->image;

  // the contact clusters change only when contacts form or break, and their local indices
  // only when the atoms are re-sorted (a neighbor-list build): relabel only then
  if (relabel || neighbor->ago == 0 || (int) cluster_of.size() != nlocal) label_clusters();
  relabel = false;
  if (nclus == 0) return;

  const int dim = domain->dimension;
  const bool rotations =
      !(domain->xperiodic || domain->yperiodic || (dim == 3 && domain->zperiodic));

  // one global sum per cluster of: m, m x (3), m v (3), L about the origin (3),
  // J about the origin (6: xx yy zz xy xz yz); the centre-of-mass values follow by the
  // parallel-axis theorem
  constexpr int NS = 16;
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
    const bool spin = dinv[i][5] != 0.0 || dinv[i][3] != 0.0 || dinv[i][4] != 0.0;
    const double I = spin ? inertia * m * radius[i] * radius[i] : 0.0;
    s[0] += m;
    for (int k = 0; k < 3; k++) {
      s[1 + k] += m * xu[k];
      s[4 + k] += m * v[i][k];
    }
    s[7] += m * (xu[1] * v[i][2] - xu[2] * v[i][1]) + I * omega[i][0];
    s[8] += m * (xu[2] * v[i][0] - xu[0] * v[i][2]) + I * omega[i][1];
    s[9] += m * (xu[0] * v[i][1] - xu[1] * v[i][0]) + I * omega[i][2];
    const double dd = xu[0] * xu[0] + xu[1] * xu[1] + xu[2] * xu[2];
    s[10] += m * (dd - xu[0] * xu[0]) + I;
    s[11] += m * (dd - xu[1] * xu[1]) + I;
    s[12] += m * (dd - xu[2] * xu[2]) + I;
    s[13] -= m * xu[0] * xu[1];
    s[14] -= m * xu[0] * xu[2];
    s[15] -= m * xu[1] * xu[2];
  }
  MPI_Allreduce(sums.data(), tot.data(), nclus * NS, MPI_DOUBLE, MPI_SUM, world);

  // per cluster: centre of mass, mean velocity u, angular velocity W = J_cm^-1 L_cm
  std::vector<double> motion((size_t) nclus * 9, 0.0);    // x_cm (3), u (3), W (3)
  for (int c = 0; c < nclus; c++) {
    const double *s = &tot[(size_t) c * NS];
    double *mo = &motion[(size_t) c * 9];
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

  // remove the rigid motion: v -= u + W x (x - x_cm), omega -= W (where spins are unknowns)
  for (int i = 0; i < nlocal; i++) {
    const int c = cluster_of[i];
    if (c < 0) continue;
    const double *mo = &motion[(size_t) c * 9];
    const double *xu = &xunwrap[3 * i];
    const double d[3] = {xu[0] - mo[0], xu[1] - mo[1], dim == 2 ? 0.0 : xu[2] - mo[2]};
    const double *W = mo + 6;
    v[i][0] -= mo[3] + W[1] * d[2] - W[2] * d[1];
    v[i][1] -= mo[4] + W[2] * d[0] - W[0] * d[2];
    if (dim == 3) v[i][2] -= mo[5] + W[0] * d[1] - W[1] * d[0];
    for (int k = 0; k < 3; k++)
      if (dinv[i][3 + k] != 0.0) omega[i][k] -= W[k];
  }
}

/* ----------------------------------------------------------------------
   adaptive step: no overlap or closing gap changes by more than alpha of
   max(itself, hfloor R_p) per step
------------------------------------------------------------------------- */

void FixSinterOverdamped::choose_dt()
{
  // pdir holds the solved velocities of owned and ghost atoms (end of solve())
  const int nlocal = atom->nlocal;

  // the limiting pair: its step, rule (1 growing overlap, 2 shrinking overlap, 3 closing gap)
  // and h / R_p (negative for a gap), reduced with MPI_MINLOC over the step
  double best = INF, best_h = 0.0;
  int best_rule = 0;
  for (const Link &l : links) {
    const double *vi = pdir[l.i], *vj = pdir[l.j];
    const double *n = l.c.n;
    const double hdot = -((vi[0] - vj[0]) * n[0] + (vi[1] - vj[1]) * n[1] + (vi[2] - vj[2]) * n[2]);
    const double h = std::max(l.c.h, hfloor * l.c.Rp);
    if (hdot == 0.0) continue;
    const double dt = alpha * h / std::fabs(hdot);
    if (dt < best) {
      best = dt;
      best_rule = hdot > 0.0 ? 1 : 2;
      best_h = l.c.h / l.c.Rp;
    }
  }
  for (const Gap &g : gaps) {
    const double *vi = pdir[g.i], *vj = pdir[g.j];
    const double closing =
        -((vi[0] - vj[0]) * g.n[0] + (vi[1] - vj[1]) * g.n[1] + (vi[2] - vj[2]) * g.n[2]);
    if (closing <= 0.0) continue;
    // land: the step may carry the gap to contact and a small overlap, no further;
    // floor: the gap shrinks by at most alpha max(gap, hfloor R_p) per step
    const double dt = gaps_land ? (g.gap + 0.1 * alpha * hfloor * g.Rp) / closing
                                : alpha * std::max(g.gap, hfloor * g.Rp) / closing;
    if (dt < best) {
      best = dt;
      best_rule = 3;
      best_h = -g.gap / g.Rp;
    }
  }
  // no particle moves more than a quarter of the skin per step: a pair outside the list
  // (and so outside the gaps above) cannot reach contact within one step
  double vmax2 = 0.0;
  for (int i = 0; i < nlocal; i++)
    vmax2 = std::max(vmax2, pdir[i][0] * pdir[i][0] + pdir[i][1] * pdir[i][1] +
                                pdir[i][2] * pdir[i][2]);
  if (vmax2 > 0.0) {
    const double dt = 0.25 * neighbor->skin / std::sqrt(vmax2);
    if (dt < best) {
      best = dt;
      best_rule = 4;
      best_h = 0.0;
    }
  }
  struct {
    double value;
    int rank;
  } mine = {best, comm->me}, winner;
  MPI_Allreduce(&mine, &winner, 1, MPI_DOUBLE_INT, MPI_MINLOC, world);
  double info[2] = {(double) best_rule, best_h};
  MPI_Bcast(info, 2, MPI_DOUBLE, winner.rank, world);
  const double crit = winner.value;
  limit_rule = (int) info[0];
  limit_h = info[1];

  // no contact moves: keep (or grow) the step; the first step may start anywhere
  const double old = update->dt;
  double dt = crit;
  // the growth limit holds across runs too (a run split into chunks takes the same steps);
  // only the very first setup, with no step taken yet, may start from the critical step
  if ((!insetup || dtprev > 0.0) && growth * old < dt) {
    dt = growth * old;
    limit_rule = 0;
  }
  if (!std::isfinite(dt)) dt = old;
  dt = std::max(std::min(dt, dtmax), dtmin);
  // land on stoptime and on the multiples of landevery: the step that would pass one ends
  // on it (a few ulp past it, so that 'time >= T' holds there and dumps by time fire), and
  // one that would stop within a step of it becomes half of the rest (no sliver steps)
  const double now = update->atime + (update->ntimestep - update->atimestep) * old;
  auto land = [&](double target) {
    const double left = target - now;
    if (!(left > 0.0)) return;
    if (dt >= left)
      dt = left + 8.0 * std::numeric_limits<double>::epsilon() * std::fabs(target);
    else if (dt > 0.5 * left)
      dt = 0.5 * left;
  };
  if (stoptime >= 0.0) land(stoptime);
  if (landevery > 0.0) land((std::floor(now / landevery + 1.0e-9) + 1.0) * landevery);
  if (!(dt > 0.0))
    error->all(FLERR, "Fix sinter/overdamped: adaptive time step is {} at step {}", dt,
               update->ntimestep);
  if (dt != old) set_dt(dt);
}

/* ----------------------------------------------------------------------
   change the time step as fix dt/reset does: the elapsed time so far is
   banked in update->atime first
------------------------------------------------------------------------- */

void FixSinterOverdamped::set_dt(double dt)
{
  update->update_time();
  update->dt = dt;
  update->dt_default = 0;
  if (force->pair) force->pair->reset_dt();
  for (auto &ifix : modify->get_fix_list())
    if (ifix != this) ifix->reset_dt();
  output->reset_dt();
}

/* ---------------------------------------------------------------------- */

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
      return limit_rule;
    case 7:
      return limit_h;
    default:
      return 0.0;
  }
}

/* ---------------------------------------------------------------------- */

int FixSinterOverdamped::pack_forward_comm(int n, int *list, double *buf, int /*pbc_flag*/,
                                           int * /*pbc*/)
{
  int m = 0;
  if (commflag == COMM_LABEL) {
    for (int i = 0; i < n; i++) buf[m++] = label[list[i]];
  } else if (commflag == COMM_ALL) {
    for (int i = 0; i < n; i++)
      for (int d = 0; d < NVEC; d++) buf[m++] = comm_array[list[i]][d];
  } else {
    for (int i = 0; i < n; i++) {
      const double *a = comm_vec + (size_t) list[i] * ndof;
      for (int k = 0; k < ndof; k++) buf[m++] = a[k];
    }
  }
  return m;
}

void FixSinterOverdamped::unpack_forward_comm(int n, int first, double *buf)
{
  int m = 0;
  const int last = first + n;
  if (commflag == COMM_LABEL) {
    for (int i = first; i < last; i++) label[i] = buf[m++];
  } else if (commflag == COMM_ALL) {
    for (int i = first; i < last; i++)
      for (int d = 0; d < NVEC; d++) comm_array[i][d] = buf[m++];
  } else {
    for (int i = first; i < last; i++) {
      double *a = comm_vec + (size_t) i * ndof;
      for (int k = 0; k < ndof; k++) a[k] = buf[m++];
    }
  }
}

int FixSinterOverdamped::pack_reverse_comm(int n, int first, double *buf)
{
  int m = 0;
  const int last = first + n;
  if (commflag == COMM_LABEL) {
    for (int i = first; i < last; i++) buf[m++] = label[i];
  } else if (commflag == COMM_ALL) {
    for (int i = first; i < last; i++)
      for (int d = 0; d < NVEC; d++) buf[m++] = comm_array[i][d];
  } else {
    for (int i = first; i < last; i++) {
      const double *a = comm_vec + (size_t) i * ndof;
      for (int k = 0; k < ndof; k++) buf[m++] = a[k];
    }
  }
  return m;
}

void FixSinterOverdamped::unpack_reverse_comm(int n, int *list, double *buf)
{
  int m = 0;
  if (commflag == COMM_LABEL) {
    for (int i = 0; i < n; i++) {
      const int j = list[i];
      label[j] = std::min(label[j], buf[m++]);
    }
  } else if (commflag == COMM_ALL) {
    for (int i = 0; i < n; i++)
      for (int d = 0; d < NVEC; d++) comm_array[list[i]][d] += buf[m++];
  } else {
    for (int i = 0; i < n; i++) {
      double *a = comm_vec + (size_t) list[i] * ndof;
      for (int k = 0; k < ndof; k++) a[k] += buf[m++];
    }
  }
}

/* ---------------------------------------------------------------------- */

double FixSinterOverdamped::memory_usage()
{
  const double cg = (double) (cg_x.capacity() + cg_r.capacity() + cg_u.capacity() +
                              cg_w.capacity() + cg_p.capacity() + cg_s.capacity() +
                              cg_z.capacity() + cg_wt.capacity() + cg_b.capacity());
  return (double) nmax * (2 * NVEC + 1) * sizeof(double) + (double) atom->nmax * 4 * sizeof(double) +
      cg * sizeof(double) + (double) links.capacity() * sizeof(Link) +
      (double) links2d.capacity() * sizeof(Link2d) + (double) gaps.capacity() * sizeof(Gap);
}
