/* -*- c++ -*- ------------------------------------------------------------
   sinternet: fix sinter/overdamped, one young contact of a step (issue #11):
   a growing contact below young R_p, or with gaps implicit a gap that may
   close within the step, solved implicitly per contact by the Newton passes
   (young_contacts.cpp, closing_gaps.cpp).

   This file is part of sinternet, distributed under the GNU General Public
   License version 2 or later (see LICENSE).
------------------------------------------------------------------------- */

#ifndef SINTERNET_YOUNG_CONTACT_H
#define SINTERNET_YOUNG_CONTACT_H

namespace LAMMPS_NS {

struct YoungContact {
  int k;    // its link in the viscous operator's links
  int g;    // a gap's index in the operator's gaps (-1: a contact)
  // overlap and c_n at the start of the step; the law's constants (c_n = kap max(h, hm)^2,
  // cmin = kap hm^2) and sintering force; c_n of the linear model and of the Newton pass
  double h0, c0, cmin, hm, kap, fs, clin, cj;
  // the mean rate over the step, the correction (cbar - clin) hdot applied in f
  double hdot, applied;
  // a closing gap: its closing time within the step (-1: none) and the share of its sintering
  // force over the step, fs (1 - tc / dt) (0: inert, it does not close)
  double tc, pull;
  // the overlap that its sintering force alone gives a free pair by the end of the step,
  // Phi(hfree) = Phi(h0) + fs dt (a closing gap: Phi(hfree) = pull dt), and the end-of-step
  // overlap at the velocities of its last pass (-inf: none yet)
  double hfree, hlast;
  // the mean c_n over the step's overlap [h0, h1], and the slope d(cbar hdot)/d(hdot) / dt of
  // the Newton passes: a closing gap resists only from contact on (Phi = 0 before it), and not
  // at all while inert; while it is open at the passes' velocities, their operator has the
  // secant to hfree (young_contacts.cpp)
  double mean(double h1) const;
  double slope(double h1) const;
  // the slope of the next pass at h1: while the contact is in touch and its overlap still
  // moves from pass to pass, the chord of Phi to hfree (which lands a free pair on its end in
  // one pass, where the tangent creeps there as Phi ~ h^3 flattens); then slope(h1)
  double pass_slope(double h1) const;
  // hfree for the step dt, and no last pass
  void set_free_overlap(double dt);
};

}    // namespace LAMMPS_NS

#endif
