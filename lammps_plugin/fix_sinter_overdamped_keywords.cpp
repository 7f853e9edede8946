/* ----------------------------------------------------------------------
   sinternet: fix sinter/overdamped, its keywords (parse_keyword, and
   fix_modify's tol and maxiter in modify_param): every error names the
   keyword, its range and what it means; and the warning of a setting that the
   size of the layer makes doubtful (warn_large_layer).
   The keywords are documented in doc/fix_sinter_overdamped.md.

   This file is part of sinternet, distributed under the GNU General Public
   License version 2 or later (see LICENSE).
------------------------------------------------------------------------- */

#include "fix_sinter_overdamped.h"

#include "comm.h"
#include "error.h"
#include "group.h"
#include "utils.h"

#include <cstring>
#include <limits>
#include <string>

using namespace LAMMPS_NS;

namespace {
constexpr double INF = std::numeric_limits<double>::infinity();
// discs from which the global step at every event (adaptive, no young contacts) gets a
// warning: at 2 000 discs every setting formed the same 37 new contacts by 1e4 s, at 8 000 the
// rim's network was hypersensitive (doc/findings.md, "the runs with the global step at every
// event"); in between not measured, so the warning starts halfway
constexpr bigint EVENT_LAYER = 4000;
}    // namespace

/* ----------------------------------------------------------------------
   one keyword and its value; every error names the keyword, its range and
   what it means
------------------------------------------------------------------------- */

void FixSinterOverdamped::parse_keyword(const std::string &key, const char *val)
{
  StepControl::Settings &s = steps.set;
  // the numbers: where they go, their range (lo < v < hi, or lo <= v with lo_closed) and
  // what they mean
  struct Number {
    const char *name;
    double *dest;
    double lo, hi;
    bool lo_closed;
    const char *meaning;
  };
  const Number numbers[] = {
      {"tol", &tol, 0.0, 1.0, false, "the relative force residual at which CG stops"},
      {"adaptive", &s.max_change, 0.0, 1.0, true,
       "the maximum relative change of an overlap per step, 0 = off"},
      {"hfloor", &s.hfloor, 0.0, 1.0, false, "the smallest overlap of the step rule, in R_p"},
      {"growth", &s.growth, 1.0, INF, false, "the largest factor between consecutive steps"},
      {"dtmin", &s.dtmin, 0.0, INF, true, "the smallest adaptive step"},
      {"dtmax", &s.dtmax, 0.0, INF, false, "the largest adaptive step"},
      {"stoptime", &s.stoptime, -INF, INF, false, "the time the adaptive step lands on"},
      {"landevery", &s.landevery, 0.0, INF, false, "the interval of landing times"},
      {"inertia", &inertia, 0.0, INF, false, "the moment of inertia factor I / (m R^2)"},
      {"amin", &neck, 0.0, 1.0, true, "the minimum neck radius / R_p of the viscous terms"},
      {"young", &s.young, 0.0, 1.0, true,
       "the overlap, in R_p, below which growing contacts are implicit, 0 = off"},
      {"shift", &factor.shift, 1.0e-12, 1.0, true,
       "precond factor's shift beta, relative to the largest C_kk / M_kk (the rounding "
       "along mechanisms grows as 1 / shift: below 1e-12 it moved discs of 50-disc layers "
       "by 0.02-0.1 R)"}};
  for (const Number &num : numbers) {
    if (key != num.name) continue;
    if (!utils::is_double(val))
      error->all(FLERR, "Fix sinter/overdamped: {} needs a number, got '{}': {} is {}", key, val,
                 key, num.meaning);
    const double value = utils::numeric(FLERR, val, false, lmp);
    const bool above = num.lo_closed ? value >= num.lo : value > num.lo;
    if (!(above && value < num.hi)) {
      const std::string range = num.hi == INF
          ? fmt::format("{} {:g}", num.lo_closed ? ">=" : ">", num.lo)
          : fmt::format("in {}{:g}, {:g})", num.lo_closed ? "[" : "(", num.lo, num.hi);
      error->all(FLERR, "Fix sinter/overdamped: {} must be {}, got {}: {} is {}", key, range, val,
                 key, num.meaning);
    }
    *num.dest = value;
    if (key == "adaptive") adaptive = value > 0.0 ? 1 : 0;
    return;
  }
  // the integers and the choices
  auto choice = [&](const char *what, std::initializer_list<const char *> names) {
    int k = 0;
    for (const char *name : names) {
      if (strcmp(val, name) == 0) return k;
      k++;
    }
    error->all(FLERR, "Fix sinter/overdamped: {} must be {}, got '{}'", key, what, val);
    return 0;
  };
  if (key == "maxiter") {
    if (!utils::is_integer(val) || (maxiter = utils::inumeric(FLERR, val, false, lmp)) < 1)
      error->all(FLERR,
                 "Fix sinter/overdamped: maxiter (CG iterations per step) must be an "
                 "integer >= 1, got '{}'",
                 val);
  } else if (key == "passes") {
    if (!utils::is_integer(val) || (maxpasses = utils::inumeric(FLERR, val, false, lmp)) < 1)
      error->all(FLERR,
                 "Fix sinter/overdamped: passes (Newton passes of the young contacts per try of "
                 "a step) must be an integer >= 1, got '{}'",
                 val);
  } else if (key == "order") {
    order = 1 + choice("1 (explicit Euler) or 2 (Adams-Bashforth 2)", {"1", "2"});
  } else if (key == "precond") {
    const int pc[] = {Unknowns::PC_GLOBALMASS, Unknowns::PC_MASS, Unknowns::PC_JACOBI,
                      Unknowns::PC_GLOBALMASS};
    const int which =
        choice("globalmass, mass, jacobi or factor", {"globalmass", "mass", "jacobi", "factor"});
    precond = pc[which];
    factor.on = which == 3;    // (its M is globalmass's)
  } else if (key == "resume") {
    s.resume = choice("yes or no (after a step cut short by a closing gap or a landing time, "
                      "the next step may return to the step before it)",
                      {"no", "yes"}) == 1;
  } else if (key == "gaps") {
    const StepControl::Settings::Gaps modes[] = {
        StepControl::Settings::Gaps::FLOOR, StepControl::Settings::Gaps::LAND,
        StepControl::Settings::Gaps::PASS, StepControl::Settings::Gaps::IMPLICIT};
    s.gaps = modes[choice("land, floor, pass or implicit", {"floor", "land", "pass", "implicit"})];
  } else {
    error->all(FLERR,
               "Fix sinter/overdamped: unknown keyword '{}' (expected tol, maxiter, adaptive, "
               "hfloor, gaps, young, passes, resume, growth, dtmin, dtmax, stoptime, "
               "landevery, order, precond, shift, inertia, amin)",
               key);
  }
}

/* ----------------------------------------------------------------------
   fix_modify ID tol T | maxiter N (between runs: the steps, their history and
   the young contacts carry on; the other keywords shape the step and are set
   once, with the fix)
------------------------------------------------------------------------- */

int FixSinterOverdamped::modify_param(int narg, char **arg)
{
  if (strcmp(arg[0], "tol") != 0 && strcmp(arg[0], "maxiter") != 0) return 0;
  if (narg < 2) error->all(FLERR, "Fix sinter/overdamped: fix_modify {} needs a value", arg[0]);
  parse_keyword(arg[0], arg[1]);
  return 2;
}

/* ----------------------------------------------------------------------
   what the size of the layer makes doubtful, said once per fix: at a tol
   above 1e-8 from LARGE_LAYER discs, the CG may leave near-mechanisms
   unresolved, which no residual shows (see the header); with the global
   step at every event from EVENT_LAYER discs, the rim's network is
   hypersensitive to the step
------------------------------------------------------------------------- */

void FixSinterOverdamped::warn_large_layer()
{
  if (warned_large) return;
  warned_large = true;
  const bigint count = group->count(igroup);
  if (comm->me != 0) return;
  if (count >= LARGE_LAYER && tol > 1.0e-8)
    error->warning(FLERR,
                   "Fix sinter/overdamped: {} discs at tol {:g}: on layers this large the CG "
                   "can leave near-mechanisms unresolved (discs far off, while the residual "
                   "meets tol); check a state with 'sinternet check-solve', or use tol 1e-8 "
                   "(on one rank with precond factor it costs about what tol 1e-5 does; "
                   "doc/check_solve.md)",
                   count, tol);
  if (count >= EVENT_LAYER && adaptive && !(steps.set.young > 0.0))
    error->warning(FLERR,
                   "Fix sinter/overdamped: {} discs with the global step at every event "
                   "(adaptive without young): on a free layer of 8 000 discs its network at the "
                   "rim was hypersensitive to the step (a 1 % change of adaptive moved the "
                   "contacts formed by 1e3 s by up to 150) and formed 65 % more new contacts "
                   "than explicit DEM towards m -> 0; use young 0.5 gaps implicit resume yes "
                   "(doc/findings.md)",
                   count);
}
