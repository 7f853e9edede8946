/* ----------------------------------------------------------------------
   sinternet: the explicit stability bound of pair sinter/coble (see
   explicit_stability.h).

   This file is part of sinternet, distributed under the GNU General Public
   License version 2 or later (see LICENSE).
------------------------------------------------------------------------- */

#include "explicit_stability.h"

#include "atom.h"
#include "comm.h"
#include "error.h"
#include "fix.h"
#include "memory.h"
#include "modify.h"
#include "update.h"

#include <cmath>
#include <cstring>

using namespace LAMMPS_NS;

ExplicitStability::~ExplicitStability()
{
  memory->destroy(sz);
}

void ExplicitStability::init()
{
  warned = false;
  on = true;
  for (const auto &ifix : modify->get_fix_list())
    if (strcmp(ifix->style, "sinter/overdamped") == 0) on = false;
}

bool ExplicitStability::begin(int nall)
{
  const bigint step = update->ntimestep;
  // (not in 'run 0', which integrates nothing: the driver's setup runs it before it sets the
  // masses, nor in a minimisation)
  collecting = on && !warned && update->dt > 0.0 && update->whichflag == 1 && update->nsteps > 0 &&
      (step == update->firststep || step % CHECK_EVERY == 0);
  if (!collecting) return false;
  if (nall > nmax) {
    nmax = atom->nmax;
    memory->destroy(sz);
    memory->create(sz, nmax, 2, "sinter/coble:stability");
  }
  for (int i = 0; i < nall; i++) sz[i][0] = sz[i][1] = 0.0;
  return true;
}

void ExplicitStability::check()
{
  if (!collecting) return;
  collecting = false;
  const int nlocal = atom->nlocal;
  struct {
    double value;
    int rank;
  } mine = {INFINITY, comm->me}, worst;
  int imin = -1;
  for (int i = 0; i < nlocal; i++) {
    if (!(sz[i][0] > 0.0)) continue;
    const double m = atom->rmass[i];
    const double bound = (sz[i][1] >= 2.0 ? 2.0 : 1.0) * m / sz[i][0];
    if (bound < mine.value) {
      mine.value = bound;
      imin = i;
    }
  }
  MPI_Allreduce(&mine, &worst, 1, MPI_DOUBLE_INT, MPI_MINLOC, world);
  const double dt = update->dt;
  if (!(dt > worst.value)) return;
  warned = true;
  double info[3] = {0.0, 0.0, 0.0};    // atom ID, mass, contacts
  if (comm->me == worst.rank && imin >= 0) {
    info[0] = (double) atom->tag[imin];
    info[1] = atom->rmass[imin];
    info[2] = sz[imin][1];
  }
  MPI_Bcast(info, 3, MPI_DOUBLE, worst.rank, world);
  if (comm->me == 0)
    error->warning(FLERR,
                   "Pair sinter/coble: timestep {:g} s exceeds the explicit stability bound "
                   "{:.3g} s of atom {} ({} contacts, mass {:.3g} kg) at step {}: velocity "
                   "Verlet of the viscous law is unstable there, and the run may go on wrong "
                   "without blowing up; lower the timestep below {:.3g} s, raise the mass to "
                   "{:.3g} kg or more, or use fix sinter/overdamped (reported once per run)",
                   dt, worst.value, (tagint) info[0], (int) info[2], info[1], update->ntimestep,
                   0.5 * worst.value, 2.0 * info[1] * dt / worst.value);
}
