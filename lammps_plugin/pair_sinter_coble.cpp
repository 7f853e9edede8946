/* ----------------------------------------------------------------------
   sinternet: pair style sinter/coble.

   Normal and tangential contact forces of Eq. (1a,b) (Wang & Chen), with
   the Coble neck a = sqrt(2 h R_p), for finite-size particles (atom_style
   sphere) in 2d or 3d.  See sinter_law.h for the conventions.

   This file is part of sinternet, distributed under the GNU General Public
   License version 2 or later (see LICENSE).
------------------------------------------------------------------------- */

#include "pair_sinter_coble.h"

#include "atom.h"
#include "comm.h"
#include "error.h"
#include "force.h"
#include "memory.h"
#include "neigh_list.h"
#include "neighbor.h"
#include "update.h"
#include "utils.h"

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

using namespace LAMMPS_NS;

namespace {
// pair_coeff keywords, in the order they are stored in restart files
const char *const KEYWORDS[] = {"temperature", "dDb0", "Qb", "gamma", "omega", "eta"};
constexpr int NKEYWORDS = 6;
}    // namespace

/* ---------------------------------------------------------------------- */

PairSinterCoble::PairSinterCoble(LAMMPS *lmp) : Pair(lmp), stability(lmp)
{
  single_enable = 1;
  single_extra = 5;    // N_s, |T_s|, a, h, dh/dt
  svector = new double[single_extra];
  restartinfo = 1;
  finitecutflag = 1;
  reinitflag = 1;
  no_virial_fdotr_compute = 1;    // forces depend on velocities and sizes: tally per pair
  comm_reverse = 2;               // the stability check's sums (explicit_stability.h)
  amin = 0.0;
  neck_floor = 0.0;

  temperature = dDb0 = Qb = gamma = omega = eta = nullptr;
  law = nullptr;
  maxrad = nullptr;
  vcache = nullptr;
  vcache_max = vcache_n = 0;
  vcache_step = -1;
}

/* ---------------------------------------------------------------------- */

PairSinterCoble::~PairSinterCoble()
{
  delete[] svector;
  if (allocated) {
    memory->destroy(setflag);
    memory->destroy(cutsq);
    memory->destroy(temperature);
    memory->destroy(dDb0);
    memory->destroy(Qb);
    memory->destroy(gamma);
    memory->destroy(omega);
    memory->destroy(eta);
    memory->destroy(law);
    memory->destroy(maxrad);
  }
  memory->destroy(vcache);
}

/* ---------------------------------------------------------------------- */

void PairSinterCoble::allocate()
{
  allocated = 1;
  const int n = atom->ntypes + 1;
  memory->create(setflag, n, n, "pair:setflag");
  memory->create(cutsq, n, n, "pair:cutsq");
  memory->create(temperature, n, n, "pair:temperature");
  memory->create(dDb0, n, n, "pair:dDb0");
  memory->create(Qb, n, n, "pair:Qb");
  memory->create(gamma, n, n, "pair:gamma");
  memory->create(omega, n, n, "pair:omega");
  memory->create(eta, n, n, "pair:eta");
  memory->create(law, n, n, "pair:law");
  memory->create(maxrad, n, "pair:maxrad");
  for (int i = 0; i < n; i++) {
    maxrad[i] = 0.0;
    for (int j = 0; j < n; j++) {
      setflag[i][j] = 0;
      cutsq[i][j] = 0.0;
      temperature[i][j] = dDb0[i][j] = Qb[i][j] = gamma[i][j] = omega[i][j] = eta[i][j] = 0.0;
      law[i][j] = SinterLaw::Coeffs{0.0, 0.0, 0.0, 0.0};
    }
  }
}

/* ----------------------------------------------------------------------
   pair_style sinter/coble [amin A]
------------------------------------------------------------------------- */

void PairSinterCoble::settings(int narg, char **arg)
{
  amin = 0.0;
  int iarg = 0;
  while (iarg < narg) {
    if (strcmp(arg[iarg], "amin") == 0) {
      if (iarg + 2 > narg) error->all(FLERR, "Pair style sinter/coble: keyword amin needs a value");
      amin = utils::numeric(FLERR, arg[iarg + 1], false, lmp);
      if (amin < 0.0 || amin >= 1.0)
        error->all(FLERR,
                   "Pair style sinter/coble: amin is the minimum neck radius in units of R_p "
                   "and must be in [0, 1), got {}",
                   arg[iarg + 1]);
      iarg += 2;
    } else {
      error->all(FLERR,
                 "Pair style sinter/coble: unknown keyword '{}' (the only setting is "
                 "'amin <a_min/R_p>'; material parameters go to pair_coeff)",
                 arg[iarg]);
    }
  }
}

/* ----------------------------------------------------------------------
   pair_coeff I J temperature T dDb0 D Qb Q gamma G omega O eta E
   (keywords in any order, all six required)
------------------------------------------------------------------------- */

void PairSinterCoble::coeff(int narg, char **arg)
{
  if (narg < 2)
    error->all(FLERR,
               "Pair coeff for sinter/coble: expected 'pair_coeff I J temperature T dDb0 D "
               "Qb Q gamma G omega O eta E'");
  if (!allocated) allocate();

  int ilo, ihi, jlo, jhi;
  utils::bounds(FLERR, arg[0], 1, atom->ntypes, ilo, ihi, error);
  utils::bounds(FLERR, arg[1], 1, atom->ntypes, jlo, jhi, error);

  double value[NKEYWORDS];
  bool given[NKEYWORDS] = {false, false, false, false, false, false};
  int iarg = 2;
  while (iarg < narg) {
    int k = 0;
    while (k < NKEYWORDS && strcmp(arg[iarg], KEYWORDS[k]) != 0) k++;
    if (k == NKEYWORDS)
      error->all(FLERR,
                 "Pair coeff for sinter/coble: unknown keyword '{}' (expected temperature, dDb0, "
                 "Qb, gamma, omega, eta)",
                 arg[iarg]);
    if (iarg + 2 > narg)
      error->all(FLERR, "Pair coeff for sinter/coble: keyword '{}' needs a value", arg[iarg]);
    if (given[k])
      error->all(FLERR, "Pair coeff for sinter/coble: keyword '{}' given twice", arg[iarg]);
    value[k] = utils::numeric(FLERR, arg[iarg + 1], false, lmp);
    given[k] = true;
    iarg += 2;
  }
  for (int k = 0; k < NKEYWORDS; k++)
    if (!given[k])
      error->all(FLERR,
                 "Pair coeff for sinter/coble: missing keyword '{}' (all six of temperature, "
                 "dDb0, Qb, gamma, omega, eta are required)",
                 KEYWORDS[k]);

  const SinterLaw::Material m{value[0], value[1], value[2], value[3], value[4], value[5]};
  if (!(m.temperature > 0.0))
    error->all(FLERR, "Pair coeff for sinter/coble: temperature must be > 0 K, got {}",
               m.temperature);
  if (!(m.dDb0 > 0.0))
    error->all(FLERR, "Pair coeff for sinter/coble: dDb0 must be > 0 m^3/s, got {}", m.dDb0);
  if (!(m.Qb >= 0.0))
    error->all(FLERR, "Pair coeff for sinter/coble: Qb must be >= 0 J/mol, got {}", m.Qb);
  if (!(m.gamma > 0.0))
    error->all(FLERR, "Pair coeff for sinter/coble: gamma must be > 0 J/m^2, got {}", m.gamma);
  if (!(m.omega > 0.0))
    error->all(FLERR, "Pair coeff for sinter/coble: omega must be > 0 m^3, got {}", m.omega);
  if (!(m.eta >= 0.0))
    error->all(FLERR, "Pair coeff for sinter/coble: eta must be >= 0, got {}", m.eta);

  int count = 0;
  for (int i = ilo; i <= ihi; i++) {
    for (int j = MAX(jlo, i); j <= jhi; j++) {
      temperature[i][j] = m.temperature;
      dDb0[i][j] = m.dDb0;
      Qb[i][j] = m.Qb;
      gamma[i][j] = m.gamma;
      omega[i][j] = m.omega;
      eta[i][j] = m.eta;
      setflag[i][j] = 1;
      count++;
    }
  }
  if (count == 0)
    error->all(FLERR, "Pair coeff for sinter/coble: no type pair I <= J in '{} {}'", arg[0],
               arg[1]);
}

/* ---------------------------------------------------------------------- */

void PairSinterCoble::init_style()
{
  if (!atom->radius_flag || !atom->rmass_flag || !atom->omega_flag || !atom->torque_flag)
    error->all(FLERR,
               "Pair style sinter/coble requires per-atom radius, mass, omega and torque: use "
               "'atom_style sphere'");
  if (comm->ghost_velocity == 0)
    error->all(FLERR,
               "Pair style sinter/coble needs the velocities of ghost atoms: use "
               "'comm_modify vel yes'");
  if (strcmp(update->unit_style, "si") != 0)
    error->all(FLERR,
               "Pair style sinter/coble takes its parameters in SI units: use 'units si' "
               "(current units: {})",
               update->unit_style);

  neighbor->add_request(this, NeighConst::REQ_SIZE);
  stability.init();
  // the own amin only, unless fix sinter/overdamped raises the floor again in its init()
  // (which follows this one): an unfixed integrator leaves no trace
  neck_floor = 0.0;

  // largest radius of each type: contacts exist only for r < R_i + R_j
  const int ntypes = atom->ntypes;
  std::vector<double> local(ntypes + 1, 0.0);
  const double *radius = atom->radius;
  const int *type = atom->type;
  for (int i = 0; i < atom->nlocal; i++) local[type[i]] = MAX(local[type[i]], radius[i]);
  MPI_Allreduce(local.data(), maxrad, ntypes + 1, MPI_DOUBLE, MPI_MAX, world);
}

/* ---------------------------------------------------------------------- */

SinterLaw::Material PairSinterCoble::material(int i, int j) const
{
  return SinterLaw::Material{temperature[i][j], dDb0[i][j],  Qb[i][j],
                             gamma[i][j],       omega[i][j], eta[i][j]};
}

/* ---------------------------------------------------------------------- */

double PairSinterCoble::init_one(int i, int j)
{
  if (setflag[i][j] == 0)
    error->all(FLERR,
               "Pair style sinter/coble: coefficients for atom types {} {} are not set; unlike "
               "types are not mixed, give 'pair_coeff {} {} ...' explicitly",
               i, j, MIN(i, j), MAX(i, j));
  if (temperature[i][j] <= 0.0)
    error->all(FLERR, "Pair style sinter/coble: temperature of types {} {} must be > 0 K, got {}",
               i, j, temperature[i][j]);

  law[i][j] = SinterLaw::derive(material(i, j));
  law[j][i] = law[i][j];
  temperature[j][i] = temperature[i][j];
  dDb0[j][i] = dDb0[i][j];
  Qb[j][i] = Qb[i][j];
  gamma[j][i] = gamma[i][j];
  omega[j][i] = omega[i][j];
  eta[j][i] = eta[i][j];

  // contacts only for overlapping spheres; the size-based neighbor list adds the skin
  double cut = maxrad[i] + maxrad[j];
  if (cut <= 0.0) cut = 1.0e-300;    // no atoms of these types yet
  return cut;
}

/* ---------------------------------------------------------------------- */

void PairSinterCoble::compute(int eflag, int vflag)
{
  ev_init(eflag, vflag);

  double **x = atom->x;
  double **v = atom->v;
  double **f = atom->f;
  double **omega_ = atom->omega;
  double **torque = atom->torque;
  const double *radius = atom->radius;
  const int *type = atom->type;
  const int nlocal = atom->nlocal;
  const int newton_pair = force->newton_pair;

  const int inum = list->inum;
  const int *ilist = list->ilist;
  const int *numneigh = list->numneigh;
  int **firstneigh = list->firstneigh;

  SinterLaw::Contact c;
  double del[3], udot[3], fi[3], ti[3], tj[3], Ts[3], hdot;
  const double neck = neck_min();

  cache_velocities();
  const bool watch = stability.begin(nlocal + atom->nghost);

  for (int ii = 0; ii < inum; ii++) {
    const int i = ilist[ii];
    const double xi = x[i][0], yi = x[i][1], zi = x[i][2];
    const double ri = radius[i];
    const int itype = type[i];
    const int *jlist = firstneigh[i];
    const int jnum = numneigh[i];

    for (int jj = 0; jj < jnum; jj++) {
      const int j = jlist[jj] & NEIGHMASK;
      del[0] = xi - x[j][0];
      del[1] = yi - x[j][1];
      del[2] = zi - x[j][2];
      const double rsq = del[0] * del[0] + del[1] * del[1] + del[2] * del[2];
      const double rj = radius[j];
      const double radsum = ri + rj;
      if (rsq >= radsum * radsum || rsq == 0.0) continue;

      const double r = std::sqrt(rsq);
      const SinterLaw::Coeffs &k = law[itype][type[j]];
      SinterLaw::contact(k, del, r, ri, rj, neck, c);
      if (watch) stability.add(i, j, c.cn, c.ct, newton_pair || j < nlocal);
      SinterLaw::relative_velocity(c, v[i], v[j], omega_[i], omega_[j], hdot, udot);
      SinterLaw::forces(c, hdot, udot, fi, ti, tj, Ts);

      f[i][0] += fi[0];
      f[i][1] += fi[1];
      f[i][2] += fi[2];
      torque[i][0] += ti[0];
      torque[i][1] += ti[1];
      torque[i][2] += ti[2];
      if (newton_pair || j < nlocal) {
        f[j][0] -= fi[0];
        f[j][1] -= fi[1];
        f[j][2] -= fi[2];
        torque[j][0] += tj[0];
        torque[j][1] += tj[1];
        torque[j][2] += tj[2];
      }
      if (evflag)
        ev_tally_xyz(i, j, nlocal, newton_pair, 0.0, 0.0, fi[0], fi[1], fi[2], del[0], del[1],
                     del[2]);
    }
  }
  if (watch) {
    if (newton_pair) comm->reverse_comm(this);
    stability.check();
  }
}

/* ----------------------------------------------------------------------
   the stability check's per-atom sums of ghost atoms, summed to their owners
------------------------------------------------------------------------- */

int PairSinterCoble::pack_reverse_comm(int n, int first, double *buf)
{
  double **sz = stability.sums();
  int m = 0;
  for (int i = first; i < first + n; i++) {
    buf[m++] = sz[i][0];
    buf[m++] = sz[i][1];
  }
  return m;
}

void PairSinterCoble::unpack_reverse_comm(int n, int *list, double *buf)
{
  double **sz = stability.sums();
  int m = 0;
  for (int k = 0; k < n; k++) {
    sz[list[k]][0] += buf[m++];
    sz[list[k]][1] += buf[m++];
  }
}

/* ----------------------------------------------------------------------
   single(): fforce * del is the normal force on i; svector holds
   N_s (signed), |T_s|, neck radius a, overlap h, dh/dt.
------------------------------------------------------------------------- */

double PairSinterCoble::single(int i, int j, int itype, int jtype, double rsq,
                               double /*factor_coul*/, double /*factor_lj*/, double &fforce)
{
  for (int k = 0; k < single_extra; k++) svector[k] = 0.0;
  fforce = 0.0;
  const double ri = atom->radius[i], rj = atom->radius[j];
  const double radsum = ri + rj;
  if (rsq >= radsum * radsum || rsq == 0.0) return 0.0;

  double **x = atom->x;
  const double del[3] = {x[i][0] - x[j][0], x[i][1] - x[j][1], x[i][2] - x[j][2]};
  const double r = std::sqrt(rsq);
  SinterLaw::Contact c;
  double udot[3], fi[3], ti[3], tj[3], Ts[3], hdot;
  SinterLaw::contact(law[itype][jtype], del, r, ri, rj, neck_min(), c);
  // the velocities the forces of this step were computed with (see cache_velocities), so that
  // N_s of compute pair/local is the applied force on any number of ranks; atom->v otherwise
  const int nall = atom->nlocal + atom->nghost;
  if (vcache_step == update->ntimestep && vcache_n == nall && i < nall && j < nall) {
    SinterLaw::relative_velocity(c, vcache[i], vcache[j], vcache[i] + 3, vcache[j] + 3, hdot, udot);
  } else {
    SinterLaw::relative_velocity(c, atom->v[i], atom->v[j], atom->omega[i], atom->omega[j], hdot,
                                 udot);
  }
  const double Ns = SinterLaw::forces(c, hdot, udot, fi, ti, tj, Ts);

  fforce = Ns / r;
  svector[0] = Ns;
  svector[1] = std::sqrt(Ts[0] * Ts[0] + Ts[1] * Ts[1] + Ts[2] * Ts[2]);
  svector[2] = c.a;
  svector[3] = c.h;
  svector[4] = hdot;
  return 0.0;
}

/* ----------------------------------------------------------------------
   keep the velocities of owned and ghost atoms that the forces of this step
   are computed with.  At output time (dumps of compute pair/local) the owned
   atoms may carry newer velocities than their ghost copies (velocity Verlet
   completes v after the force; the ghosts keep the half-step values), so
   evaluating the law with atom->v would mix the two across ranks.
   fix sinter/overdamped calls this again after its solve, once the ghosts
   carry the solved velocities too.
------------------------------------------------------------------------- */

void PairSinterCoble::cache_velocities()
{
  const int nall = atom->nlocal + atom->nghost;
  grow_vcache(nall);
  double **v = atom->v, **w = atom->omega;
  for (int i = 0; i < nall; i++)
    for (int k = 0; k < 3; k++) {
      vcache[i][k] = v[i][k];
      vcache[i][3 + k] = w[i][k];
    }
}

void PairSinterCoble::cache_velocities(double *const *vw)
{
  const int nall = atom->nlocal + atom->nghost;
  grow_vcache(nall);
  for (int i = 0; i < nall; i++)
    for (int k = 0; k < 6; k++) vcache[i][k] = vw[i][k];
}

void PairSinterCoble::grow_vcache(int nall)
{
  if (nall > vcache_max) {
    vcache_max = atom->nmax;
    memory->grow(vcache, vcache_max, 6, "pair:vcache");
  }
  vcache_n = nall;
  vcache_step = update->ntimestep;
}

/* ---------------------------------------------------------------------- */

void PairSinterCoble::write_restart_settings(FILE *fp)
{
  fwrite(&amin, sizeof(double), 1, fp);
}

void PairSinterCoble::read_restart_settings(FILE *fp)
{
  if (comm->me == 0) utils::sfread(FLERR, &amin, sizeof(double), 1, fp, nullptr, error);
  MPI_Bcast(&amin, 1, MPI_DOUBLE, 0, world);
}

/* ---------------------------------------------------------------------- */

void PairSinterCoble::write_restart(FILE *fp)
{
  write_restart_settings(fp);
  for (int i = 1; i <= atom->ntypes; i++) {
    for (int j = i; j <= atom->ntypes; j++) {
      fwrite(&setflag[i][j], sizeof(int), 1, fp);
      if (setflag[i][j]) {
        const double vals[NKEYWORDS] = {temperature[i][j], dDb0[i][j],  Qb[i][j],
                                        gamma[i][j],       omega[i][j], eta[i][j]};
        fwrite(vals, sizeof(double), NKEYWORDS, fp);
      }
    }
  }
}

void PairSinterCoble::read_restart(FILE *fp)
{
  read_restart_settings(fp);
  allocate();
  const int me = comm->me;
  for (int i = 1; i <= atom->ntypes; i++) {
    for (int j = i; j <= atom->ntypes; j++) {
      if (me == 0) utils::sfread(FLERR, &setflag[i][j], sizeof(int), 1, fp, nullptr, error);
      MPI_Bcast(&setflag[i][j], 1, MPI_INT, 0, world);
      if (setflag[i][j]) {
        double vals[NKEYWORDS];
        if (me == 0) utils::sfread(FLERR, vals, sizeof(double), NKEYWORDS, fp, nullptr, error);
        MPI_Bcast(vals, NKEYWORDS, MPI_DOUBLE, 0, world);
        temperature[i][j] = vals[0];
        dDb0[i][j] = vals[1];
        Qb[i][j] = vals[2];
        gamma[i][j] = vals[3];
        omega[i][j] = vals[4];
        eta[i][j] = vals[5];
      }
    }
  }
}

/* ----------------------------------------------------------------------
   per type-pair parameters for fix adapt (e.g. a heating schedule)
------------------------------------------------------------------------- */

void *PairSinterCoble::extract(const char *str, int &dim)
{
  dim = 2;
  if (strcmp(str, "temperature") == 0) return (void *) temperature;
  if (strcmp(str, "dDb0") == 0) return (void *) dDb0;
  if (strcmp(str, "Qb") == 0) return (void *) Qb;
  if (strcmp(str, "gamma") == 0) return (void *) gamma;
  if (strcmp(str, "omega") == 0) return (void *) omega;
  if (strcmp(str, "eta") == 0) return (void *) eta;
  dim = 0;
  if (strcmp(str, "amin") == 0) return (void *) &amin;
  return nullptr;
}

/* ---------------------------------------------------------------------- */

double PairSinterCoble::memory_usage()
{
  const double n = atom->ntypes + 1;
  return Pair::memory_usage() + n * n * (6 * sizeof(double) + sizeof(SinterLaw::Coeffs)) +
      (double) vcache_max * 6 * sizeof(double) + stability.memory_usage();
}
