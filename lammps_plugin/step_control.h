/* -*- c++ -*- ------------------------------------------------------------
   sinternet: the adaptive time step of fix sinter/overdamped.

   After a solve: no overlap changes by more than max_change of
   max(itself, hfloor R_p) per step, a closing gap lands on contact (gaps
   land) or shrinks geometrically (gaps floor), no particle moves more than
   a quarter of the neighbor skin; then the growth limit (from the step
   before an event with resume yes), dtmin, dtmax and the landing on
   stoptime and the multiples of landevery.
   See doc/fix_sinter_overdamped.md.

   This file is part of sinternet, distributed under the GNU General Public
   License version 2 or later (see LICENSE).
------------------------------------------------------------------------- */

#ifndef SINTERNET_STEP_CONTROL_H
#define SINTERNET_STEP_CONTROL_H

#include "pointers.h"
#include "viscous_operator.h"

#include <limits>
#include <string>

namespace LAMMPS_NS {

class StepControl : protected Pointers {
 public:
  // what limited the step (f_ID[7])
  enum Rule { GROWTH_OR_BOUND = 0, GROWING = 1, SHRINKING = 2, CLOSING_GAP = 3, SKIN = 4 };

  // the settings and their defaults
  struct Settings {
    double max_change = 0.1;    // 'adaptive': max relative change of an overlap per step
    double hfloor = 3.0e-4;     // overlaps below hfloor R_p count as hfloor R_p
    double growth = 1.2;        // max factor between consecutive steps
    double dtmin = 0.0;
    double dtmax = std::numeric_limits<double>::infinity();
    double stoptime = -1.0;    // land on this time (< 0: none)
    double landevery = 0.0;    // ... and on its multiples (0: none)
    // 'gaps': how a closing gap limits the step.  FLOOR: it shrinks geometrically; LAND: it
    // may close within one step, landing on a small overlap; PASS: ... and pass into a young
    // contact (needs young); IMPLICIT: it closes within the step, from its closing time on
    // (needs young; a gap that closes unforeseen lands)
    enum class Gaps { FLOOR, LAND, PASS, IMPLICIT };
    Gaps gaps = Gaps::LAND;
    int order = 2;          // of the integrator (1 Euler, 2 AB2), for the stability limits
    double young = 0.0;     // growing overlaps below young R_p are implicit: no limit
    bool resume = false;    // after a step cut short by an event, return to the step before

    bool gaps_land() const { return gaps != Gaps::FLOOR; }
    bool gaps_pass() const { return gaps == Gaps::PASS; }
    bool gaps_implicit() const { return gaps == Gaps::IMPLICIT; }
  };

  StepControl(class LAMMPS *lmp) : Pointers(lmp), set(), rule(GROWTH_OR_BOUND), rule_h(0.0) {}

  // the settings are consistent and the step rule is stable with the integrator of this
  // order (1 Euler, 2 AB2): errors name the keyword to change
  void check(int order) const;

  // the next step from the solved velocities vel (v in the first 3 entries, owned and
  // ghost atoms) of the contacts and gaps of op; old: the current step; limit_growth: the
  // growth limit applies (all but the very first solve)
  double choose(const ViscousOperator &op, double *const *vel, double old, bool limit_growth);
  // the largest step the bounds allow (growth, dtmin, dtmax, landing), no contact rule
  double bound(double old, bool limit_growth);
  // the largest step by the skin rule alone (the adaptive step's), over all ranks
  double skin_step(double *const *vel) const;

  // change the time step as fix dt/reset does (the elapsed time so far is banked in
  // update->atime first) and tell the pair, the fixes but self, and the output
  void set_dt(double dt, class Fix *self);

  // the overlap a landing gap is given, in units of R_p (also the AB2 guard's scale)
  double landing_overlap() const { return 0.1 * set.max_change * set.hfloor; }

  // a fixed step (no adaptive) that cannot be accurate stops the run with an error naming
  // the keyword to change: an overlap that changes by more than the stability limit of the
  // integrator in one step, a gap that closes into an overlap above hfloor R_p, a particle
  // that moves by more than half the neighbor skin (pairs outside the list could meet unseen)
  void check_fixed(const ViscousOperator &op, double *const *vel, double dt, int order);

  Settings set;
  // the very first step of a fresh run with gaps implicit: young growing contacts above
  // hfloor R_p limit it by the overlap rule too (nothing else sets its scale: the rates of the
  // established necks at t = 0 do; a new neck's fast start is the implicit law's)
  bool first = false;
  // ... and the step it would take without the closing gaps (gaps_free: they set no limit)
  bool gaps_free = false;
  const class PairSinterCoble *pair = nullptr;    // the law's coefficients (gaps pass)
  int rule;                                       // what limited the last step
  double rule_h;                                  // h / R_p of that pair (negative: a gap)
  tagint rule_tags[2] = {0, 0};                   // its atoms (0: none)
  // resume: the step before the last one that a closing gap or a landing time cut short (the
  // next step may grow from it instead of from the cut step; 0: none); the calls of one
  // timestep (the young passes may choose again) share the base of the step before, and the
  // last call's cut counts
  double resume_base = 0.0, resume_pending = 0.0;
  bigint resume_at = -1;

 private:
  // the largest step by the rules: overlaps change by at most A max(h, hfloor R_p), gaps
  // land with at most the overlap land R_p (gaps_land) or shrink by A max(gap, hfloor R_p),
  // no particle moves more than skin_fraction of the skin
  struct Limits {
    double A, land, skin_fraction;
    bool gaps_land;
  };
  double critical(const ViscousOperator &op, double *const *vel, const Limits &lim);
  double skin_room(double *const *vel, double fraction, int &imax) const;
  static constexpr double ADAPTIVE_SKIN_FRACTION = 0.25;
  // the growth, dtmin/dtmax and landing bounds on a step dt (op, vel: for the hard limits of a
  // step that dtmin forces up; null: none)
  double limit(double dt, const ViscousOperator *op, double *const *vel, double old,
               bool limit_growth);
  double pass_overlap(const ViscousOperator::Gap &g, double closing) const;
  // the largest step within the hard limits of check_fixed
  double hard_limit(const ViscousOperator &op, double *const *vel, int order);
  std::string explain(double dt, double safe, int order) const;
  void land(double &dt, double now, double target) const;
  void resume_step();
};

}    // namespace LAMMPS_NS

#endif
