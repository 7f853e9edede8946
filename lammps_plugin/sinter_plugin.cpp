/* ----------------------------------------------------------------------
   sinternet: registration of the plugin's styles with LAMMPS.

   The LAMMPS wheel ships no lammpsplugin.h, so the registration record is
   declared here as documented in the LAMMPS manual ("Writing plugins"): a
   plain C struct handed to the register callback by lammpsplugin_init().

   This file is part of sinternet, distributed under the GNU General Public
   License version 2 or later (see LICENSE).
------------------------------------------------------------------------- */

#include "lammps.h"

#include "fix_sinter_overdamped.h"
#include "pair_sinter_coble.h"

// The LAMMPS version the plugin is compiled for: from version.h in a LAMMPS source tree, or
// defined by CMakeLists.txt from the version of the lammps wheel (whose headers have none)
#if !defined(LAMMPS_VERSION) && __has_include("version.h")
#include "version.h"
#endif
#ifndef LAMMPS_VERSION
#error "sinternet: LAMMPS_VERSION is not defined: build the plugin through CMakeLists.txt"
#endif

using namespace LAMMPS_NS;

extern "C" {
typedef void *(lammpsplugin_factory1) (void *);
typedef void *(lammpsplugin_factory2) (void *, int, char **);

typedef struct {
  const char *version;
  const char *style;
  const char *name;
  const char *info;
  const char *author;
  union {
    lammpsplugin_factory1 *v1;
    lammpsplugin_factory2 *v2;
  } creator;
  void *handle;
} lammpsplugin_t;

typedef void (*lammpsplugin_regfunc)(lammpsplugin_t *, void *);

void lammpsplugin_init(void *lmp, void *handle, void *regfunc);
}

namespace {
// LAMMPS owns (and deletes) the styles these factories create
Pair *make_pair_sinter_coble(LAMMPS *lmp)
{
  return new PairSinterCoble(lmp);
}

Fix *make_fix_sinter_overdamped(LAMMPS *lmp, int argc, char **argv)
{
  return new FixSinterOverdamped(lmp, argc, argv);
}
}    // namespace

void lammpsplugin_init(void *lmp, void *handle, void *regfunc)
{
  auto register_plugin = (lammpsplugin_regfunc) regfunc;
  // the version of the headers the plugin was compiled with: LAMMPS warns when it loads the
  // plugin into a different version (the classes' layout may differ)
  lammpsplugin_t plugin;
  plugin.version = LAMMPS_VERSION;
  plugin.style = "pair";
  plugin.name = "sinter/coble";
  plugin.info = "Coble-growth sintering contact law (Wang & Chen, Eq. 1), sinternet";
  plugin.author = "sinternet developers";
  plugin.creator.v1 = (lammpsplugin_factory1 *) &make_pair_sinter_coble;
  plugin.handle = handle;
  (*register_plugin)(&plugin, lmp);

  plugin.style = "fix";
  plugin.name = "sinter/overdamped";
  plugin.info = "Inertia-free integrator of the sintering law (matrix-free CG), sinternet";
  plugin.creator.v2 = (lammpsplugin_factory2 *) &make_fix_sinter_overdamped;
  (*register_plugin)(&plugin, lmp);
}
