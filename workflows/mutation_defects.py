"""The defects of the mutation check (workflows/mutation_check.py): one deliberate defect per
entry, a textual replacement in one file, with the tests that should catch it."""

from __future__ import annotations

import re
from dataclasses import dataclass, field

LAW = "lammps_plugin/sinter_law.h"
FIX = "lammps_plugin/fix_sinter_overdamped.cpp"
UNKNOWNS = "lammps_plugin/unknowns.cpp"
POLY = "python/sinternet/network/polygons.py"
ANALYZE = "python/sinternet/analyze.py"
STEP = "lammps_plugin/step_control.cpp"
RERUNS = "python/sinternet/refine/reruns.py"
YOUNG = "lammps_plugin/young_contacts.cpp"
GAPS = "lammps_plugin/closing_gaps.cpp"
EV = "tests/test_overdamped_events.py"
KEYWORDS = "lammps_plugin/fix_sinter_overdamped_keywords.cpp"
SOLVERS = "python/sinternet/soft_modes/solvers.py"
FACTOR = "lammps_plugin/factor_preconditioner.cpp"
T_FACTOR = "tests/test_overdamped_factor.py"
T_MPI = "tests/test_overdamped_mpi.py"
ADDED_LINKS = "lammps_plugin/factor_added_links.cpp"
T_YOUNG = "tests/test_overdamped_young.py"
T_FACTOR_MPI = "tests/test_overdamped_mpi.py::test_structures_split_over_two_ranks[precond factor]"
T_FACTOR_4 = "tests/test_overdamped_mpi.py::test_factor_on_four_ranks"

# test groups (pytest node ids, relative to the repository); the targeted runs keep MPI tests
# few (2 ranks on a shared, oversubscribed machine are slow); '--tests all' runs everything
OD = "tests/test_overdamped.py"
PS = "tests/test_pair_style.py"
T_CLOSED = [
    f"{OD}::test_two_particles_closed_form",
    f"{PS}::test_two_particles_follow_closed_form",
    "tests/test_overdamped_3d.py",
]
T_DIRECT = [
    f"{OD}::test_cg_equals_direct_sparse_solve",
    "tests/test_overdamped_groups.py",
    "tests/test_overdamped_3d.py",
]
T_GHOST = [
    "tests/test_overdamped_periodic.py",
    "tests/test_overdamped_mpi.py::test_structures_split_over_two_ranks",
]
T_POLY = [
    "tests/test_network_polygons.py",
    "tests/test_analyze.py::test_square_patch_series",
    "tests/test_analyze.py::test_hexagon_new_contacts_ring_and_split",
]


@dataclass
class Defect:
    """One deliberate defect: in ``path`` replace ``old`` (exact text, or a regular expression
    if ``regex``) by ``new``; ``tests`` are the pytest node ids that should catch it."""

    name: str
    what: str
    path: str
    old: str
    new: str
    tests: list[str] = field(default_factory=list)
    regex: bool = False

    def hits(self, text: str) -> int:
        """How often the target occurs in ``text``."""
        return len(re.findall(self.old, text, flags=re.M)) if self.regex else text.count(self.old)

    def apply(self, text: str) -> str:
        """The text with the defect; SystemExit unless the target occurs exactly once."""
        hits = self.hits(text)
        if hits != 1:
            raise SystemExit(
                f"mutation_check: error: defect '{self.name}': its target occurs "
                f"{hits} times in {self.path} (expected exactly once); re-target "
                f"its snippet in workflows/mutation_defects.py"
            )
        if self.regex:
            return re.sub(self.old, self.new, text, count=1, flags=re.M)
        return text.replace(self.old, self.new, 1)


DEFECTS = [
    Defect(
        "ts_sign",
        "sign of T_s reversed (the law: pair style, 3D operator)",
        LAW,
        "Ts[0] = -c.ct * udot[0];\n  Ts[1] = -c.ct * udot[1];\n  Ts[2] = -c.ct * udot[2];",
        "Ts[0] = c.ct * udot[0];\n  Ts[1] = c.ct * udot[1];\n  Ts[2] = c.ct * udot[2];",
        [
            f"{PS}::test_tangential_force_by_hand",
            f"{PS}::test_forces_match_independent_sum_over_contacts",
        ]
        + T_DIRECT,
    ),
    Defect(
        "ts_sign_2d",
        "sign of T_s reversed in the fix's 2D operator",
        LAW,
        "const double ft = q.c[1] * gt;",
        "const double ft = -q.c[1] * gt;",
        T_DIRECT,
    ),
    Defect(
        "lever_arms_R",
        "lever arms l_i, l_j set to R_i, R_j",
        LAW,
        "c.li = 0.5 * (r + (ri - rj) * (ri + rj) * rinv);\n  c.lj = r - c.li;",
        "c.li = ri;\n  c.lj = rj;",
        [f"{PS}::test_forces_obey_newton_and_conserve_angular_momentum"] + T_DIRECT,
    ),
    Defect(
        "cn_a2", "a^4 -> a^2 in c_n", LAW, "c.cn = k.kn * a2 * a2;", "c.cn = k.kn * a2;", T_CLOSED
    ),
    Defect(
        "fs_one",
        "9/8 -> 1 in F_s",
        LAW,
        "c.ks = 9.0 / 8.0 * PI * m.gamma;",
        "c.ks = PI * m.gamma;",
        T_CLOSED,
    ),
    Defect(
        "amin_in_fs",
        "amin used in the sintering force (F_s scaled by a / max(a, amin R_p))",
        LAW,
        "c.Fs = k.ks * c.Rp;",
        "c.Fs = k.ks * c.Rp * std::sqrt(2.0 * c.h * c.Rp / a2);",
        [f"{OD}::test_new_contact_regularisation_bias", "tests/test_overdamped_3d.py"],
    ),
    Defect(
        "tol_ignored",
        "the tol keyword ignored by the solve (its default 1e-6 used)",
        "lammps_plugin/fix_sinter_overdamped_solve.cpp",
        "                                    : tol * bnorm;\n"
        "  const bool chronopoulos_gear = tol >= 1.0e-9;",
        "                                    : 1.0e-6 * bnorm;\n"
        "  const bool chronopoulos_gear = true;",
        [T_DIRECT[0], f"{OD}::test_errors", "tests/test_overdamped_3d.py"],
    ),
    Defect(
        "ab2_to_euler",
        "AB2 -> explicit Euler",
        FIX,
        "    const bool two = ab2 && vprev[i][PREV_SET] != 0.0;",
        "    const bool two = false && ab2 && vprev[i][PREV_SET] != 0.0;",
        [f"{OD}::test_two_particles_closed_form", "tests/test_overdamped_3d.py"],
    ),
    Defect(
        "event_layer_warning_off",
        "no warning for the global step at every event on a large layer",
        "lammps_plugin/fix_sinter_overdamped_keywords.cpp",
        "constexpr bigint EVENT_LAYER = 4000;",
        "constexpr bigint EVENT_LAYER = 4000000;",
        ["tests/test_fix_safety.py::test_large_layer_warns_of_the_global_step_at_every_event"],
    ),
    Defect(
        "mechanisms_off",
        "mass-orthogonal treatment of mechanisms off (globalmass acts as jacobi)",
        UNKNOWNS,
        "diag[i][d] = 1.0 / mi[d / 3];",
        "diag[i][d] = 1.0 / diag[i][d];",
        [
            f"{OD}::test_hinge_takes_the_explicit_limit",
            "tests/test_overdamped_3d.py",
            "tests/test_overdamped_groups.py",
        ],
    ),
    Defect(
        "ghost_forward_dropped",
        "forward comm of the CG vector to ghosts dropped (apply)",
        FIX,
        "comm_vec = in;\n  comm->forward_comm(this, ndof);",
        "comm_vec = in;",
        T_GHOST,
    ),
    Defect(
        "ghost_reverse_dropped",
        "reverse comm of ghost contributions dropped (apply)",
        FIX,
        "comm_vec = out;\n    comm->reverse_comm(this, ndof);",
        "comm_vec = out;",
        T_GHOST,
    ),
    Defect(
        "label_reverse_dropped",
        "reverse comm of the cluster labels dropped",
        FIX,
        "if (reverse)\n        comm->reverse_comm(this, 1);\n      else\n"
        "        comm->forward_comm(this, 1);",
        "if (!reverse) comm->forward_comm(this, 1);",
        [T_GHOST[1]],
    ),
    Defect(
        "union_find_not_min",
        "a union-find root keeps one side's label, not the smaller of the two",
        "lammps_plugin/free_clusters.cpp",
        "const double m = std::min(label[a], label[b]);",
        "const double m = label[b];",
        ["tests/test_overdamped_mpi.py::test_clusters_of_a_percolation_lattice"],
    ),
    Defect(
        "stall_as_maxiter",
        "a stalled CG residual reported as the iteration limit",
        "lammps_plugin/cg_solver.cpp",
        "res.status = floor ? Status::STALLED : Status::MAXITER;",
        "res.status = Status::MAXITER;",
        ["tests/test_overdamped_groups.py::test_load_on_a_mechanism_is_an_error"],
    ),
    Defect(
        "rigid_one_pin",
        "two rigid sets joined by one pin taken as one rigid set",
        "python/sinternet/soft_modes/rigid_sets.py",
        "pairs = [tuple(k) for k in keys[counts >= 2]]  # rule 3",
        "pairs = [tuple(k) for k in keys[counts >= 1]]  # rule 3",
        ["tests/test_coarse_space.py", "tests/test_check_solve.py"],
    ),
    Defect(
        "soft_space_unprojected",
        "the soft modes used as a coarse space without their projection off the null space",
        "python/sinternet/soft_modes/floppy.py",
        "return z, nb, _solve_gram(modes, (nb.T @ mz).toarray())",
        "return z, nb, 0.0 * _solve_gram(modes, (nb.T @ mz).toarray())",
        ["tests/test_coarse_space.py::test_soft_space_keeps_the_mechanisms"],
    ),
    Defect(
        "direct_unprojected",
        "the direct m -> 0 solve of check-solve left with the null-space part of its "
        "particular solution",
        "python/sinternet/soft_modes/direct.py",
        "v, v2 = (u - null_part(modes, u) for u in (v1, refined(v1)))",
        "v, v2 = (u - 0.0 * null_part(modes, u) for u in (v1, refined(v1)))",
        ["tests/test_check_solve.py"],
    ),
    Defect(
        "soft_triangles_rigid",
        "check-solve certifies nearly collinear body triangles as rigid (hiding their "
        "near-mechanism in the core)",
        "python/sinternet/soft_modes/check.py",
        "STIFF_TRIANGLES = 1e-2",
        "STIFF_TRIANGLES = 1e-6",
        ["tests/test_check_solve.py"],
    ),
    Defect(
        "polygon_orientation",
        "face walk orientation reversed (the next half-edge "
        "counter-clockwise instead of clockwise)",
        POLY,
        "nxt = order[first[v] + (local - 1) % np.maximum(deg[v], 1)]",
        "nxt = order[first[v] + (local + 1) % np.maximum(deg[v], 1)]",
        T_POLY,
    ),
    Defect(
        "lens_dropped",
        "lens term dropped from the pore area",
        POLY,
        "half_lens = 0.5 * lens_area(dist, radius[o], radius[d])",
        "half_lens = 0.0 * lens_area(dist, radius[o], radius[d])",
        T_POLY,
    ),
    Defect(
        "high_threshold_prev_frame",
        "high-force threshold off by one frame (the previous analysed frame's mean |N_s|)",
        ANALYZE,
        "    high = high_force_mask(N_s, state.high_factor)\n",
        "    high = (absN > state.high_factor * getattr(state, '_prev_mean', mean)\n"
        "            * (1 + 1e-9)) if m else np.zeros(0, dtype=bool)\n"
        "    state._prev_mean = mean\n",
        [
            "tests/test_analyze.py::test_hexagon_new_contacts_ring_and_split",
            "tests/test_analyze.py::test_high_factor_changes_high_contacts",
            "tests/test_network_events.py",
            "tests/test_analyze_high_force.py",
        ],
    ),
    Defect(
        "resume_ignored",
        "resume yes ignored (the step after a cut grows from the cut step)",
        STEP,
        "set.resume && limit_growth ? std::max(old, resume_base) : old;",
        "set.resume && limit_growth ? old : old;",
        [f"{EV}::test_resume_returns_to_the_step_before_a_landing"],
    ),
    Defect(
        "young_one_pass",
        "the young contacts' Newton passes stop after one (inexact) pass, converged or not",
        YOUNG,
        "if (rn <= tol * last_bnorm) return true;",
        "if (rn <= tol * last_bnorm || it >= 1) return true;",
        [
            "tests/test_overdamped_young.py::test_young_free_pair_is_exact_at_any_step",
            "tests/test_overdamped_young.py::test_young_contact_in_a_hinge",
            f"{EV}::test_fast_closing_gap_forms_its_contact",
        ],
    ),
    Defect(
        "young_chord_dropped",
        "the young contacts' Newton passes take the tangent c_n(h1), never the chord to the free end",
        YOUNG,
        "  if (!touching || !moving || !(std::fabs(h1 - hfree) > 1.0e-3 * hm)) return slope(h1);",
        "  if (touching || !touching) return slope(h1);",
        ["tests/test_overdamped_young.py::test_young_free_pair_is_exact_at_any_step"],
    ),
    Defect(
        "factor_update_off",
        "precond factor: every round of closing gaps factorises anew (no Woodbury update)",
        ADDED_LINKS,
        "  if (stale || !factored || drifted()) return false;    // (the same on every rank)",
        "  return false;",
        [
            f"{T_FACTOR}::test_factor_run_with_young_contacts_and_closing_gaps_matches_globalmass",
            f"{T_FACTOR}::test_factor_update_for_closing_gaps_keeps_solves_exact",
            f"{T_MPI}::test_factor_update_serves_gaps_closing_between_the_ranks",
        ],
    ),
    Defect(
        "factor_update_shared_twice",
        "precond factor: a closing gap between two ranks' atoms enters the update twice",
        ADDED_LINKS,
        "    if (std::find(seen.begin(), seen.end(), pair) != seen.end()) continue;",
        "    if (std::find(seen.begin(), seen.end(), pair) != seen.end() && false) continue;",
        [f"{T_MPI}::test_factor_update_serves_gaps_closing_between_the_ranks"],
    ),
    Defect(
        "factor_update_uncorrected",
        "precond factor: the Woodbury update's correction is dropped (the factor lacks the links)",
        "lammps_plugin/factor_link_update.cpp",
        "  if (k == 0) return;\n",
        "  if (k >= 0) return;\n",
        [f"{T_FACTOR}::test_factor_update_for_closing_gaps_keeps_solves_exact"],
    ),
    Defect(
        "factor_shift_kept",
        "precond factor: a shift raised after a failed solve stays for the rest of the run",
        FACTOR,
        "    if (served++ < hold) return;",
        "    return;",
        [
            f"{T_FACTOR}::test_a_failed_factor_solve_is_done_again_at_a_larger_shift",
            f"{T_FACTOR}::test_a_shift_that_fails_again_at_once_is_kept_twice_as_long",
        ],
    ),
    Defect(
        "factor_shift_hold_not_doubled",
        "precond factor: a raised shift that fails again at once is not kept any longer",
        FACTOR,
        "  if (back) hold = std::max<bigint>(1, 2 * hold);",
        "  if (back) hold = 0;",
        [f"{T_FACTOR}::test_a_shift_that_fails_again_at_once_is_kept_twice_as_long"],
    ),
    Defect(
        "retry_from_last_try",
        "gaps implicit: a try of the step after one whose gaps closed goes on from its "
        "velocities, not from the step's start",
        YOUNG,
        "  if (after_gaps) move_to_step_start(dt);",
        "",
        [f"{T_YOUNG}::test_passes_that_do_not_converge_halve_the_step"],
    ),
    Defect(
        "output_forces_of_the_step",
        "young contacts: the dumps report the law at the step's velocities (the young necks' "
        "mean c_n over the step), not the balance at the frame",
        FIX,
        "  if (output_now) pair->cache_velocities(instant.v);\n  next_reneighbor",
        "  next_reneighbor",
        ["tests/test_overdamped_output_forces.py"],
    ),
    Defect(
        "swing_check_off",
        "fix sinter/overdamped: atoms whose velocity reverses step after step go unreported",
        "lammps_plugin/solve_checks.cpp",
        "  if (swing_seen) return;",
        "  return;",
        [
            "tests/test_overdamped_periodic.py::"
            "test_a_bent_bridge_that_the_step_throws_from_side_to_side_is_reported"
        ],
    ),
    Defect(
        "gap_pull_whole_step",
        "gaps implicit: a gap closing inside a step pulls from the step's start, not from tc",
        GAPS,
        "y.pull = y.fs * (1.0 - y.tc / dt);",
        "y.pull = y.fs;",
        [
            "tests/test_overdamped_young.py::test_gap_closing_inside_a_step_is_exact",
            f"{EV}::test_fast_closing_gap_forms_its_contact",
        ],
    ),
    Defect(
        "newton_line_search_dropped",
        "the young contacts' Newton passes take every full step (no line search)",
        YOUNG,
        "  if (!(g0 < 0.0)) return 1.0;",
        "  return 1.0;",
        [
            "tests/test_overdamped_young.py::test_young_contact_in_a_hinge",
            "tests/test_overdamped_young.py::test_gap_closing_inside_a_step_is_exact",
            f"{EV}::test_fast_closing_gap_forms_its_contact",
            f"{T_FACTOR}::test_factor_run_with_young_contacts_and_closing_gaps_matches_globalmass",
        ],
    ),
    Defect(
        "refine_landing_dropped",
        "refine: an adaptive re-run does not land on its dense frames",
        RERUNS,
        '        v["frames"] = _landing_frames(sched.points, float(window_times[1]))\n',
        "",
        ["tests/test_refine.py::test_overdamped_window_frames_by_time"],
    ),
    Defect(
        "fix_modify_ignored",
        "fix_modify ID tol T is accepted but changes nothing",
        KEYWORDS,
        "  parse_keyword(arg[0], arg[1]);\n  return 2;",
        "  return 2;",
        ["tests/test_fix_safety.py::test_fix_modify_sets_the_tol_between_runs"],
    ),
    Defect(
        "shifted_factor_by_identity",
        "the shifted factor adds beta times the mean mass to every entry (C + beta I: unsafe)",
        SOLVERS,
        "d = system.mass if diagonal is None else diagonal",
        "d = np.full(len(system.mass), system.mass[system.live].mean())",
        ["tests/test_coarse_space.py::test_shifted_factor_keeps_the_mechanisms"],
    ),
    Defect(
        "default_tol_goal_without_max",
        "the default-tol study counts a layer within the goal on its RMS alone",
        "workflows/default_tol_study.py",
        '            and e["max_dx_over_R"] <= MAX_GOAL,',
        "",
        ["tests/test_default_tol_study.py::test_counts_follow_the_goal"],
    ),
    Defect(
        "factor_shift_by_one_mass",
        "precond factor adds beta times the first entry's mass to every entry (C + beta m I)",
        FACTOR,
        "bm[k * 4] = beta * mi[unknowns.dofs[k] / 3];",
        "bm[k * 4] = beta * atom->rmass[0];",
        [T_FACTOR],
    ),
    Defect(
        "factor_kept_over_new_positions",
        "precond factor keeps its factor when the positions change (a stale C_f)",
        FACTOR,
        "  stale = true;\n  held.new_step();",
        "  held.new_step();",
        [T_FACTOR],
    ),
    Defect(
        "v0_restore_pulls_dropped",
        "gaps implicit: the passes' start at the step's start V0 leaves out the pulls of the"
        " gaps active in the step",
        GAPS,
        "    if (y.g >= 0 && y.pull > 0.0) young_add_normal(y, -y.pull);",
        "",
        [
            f"{T_FACTOR}::test_closing_gaps_whose_passes_restart_from_the_step_start_stay_accurate",
            f"{T_FACTOR}::test_closing_gaps_restart_from_the_step_start_on_another_layer",
        ],
    ),
    Defect(
        "first_step_resume_from_first_try",
        "gaps implicit: the very first step's uncut step (where resume returns to) is taken at"
        " the velocities of its first try, at the user's timestep",
        YOUNG,
        "    if (steps.first) {",
        "    if (steps.first && round == 0) {",
        [f"{T_YOUNG}::test_gaps_implicit_from_a_far_too_long_first_timestep"],
    ),
    Defect(
        "gaps_activated_in_first_step",
        "gaps implicit: the very first step activates its closing gaps (no velocities yet to tell"
        " when they close)",
        YOUNG,
        "if (steps.set.gaps_implicit() && !(insetup && dtprev == 0.0))",
        "if (steps.set.gaps_implicit())",
        [f"{T_YOUNG}::test_gaps_implicit_from_a_far_too_long_first_timestep"],
    ),
    Defect(
        "factor_shift_never_raised",
        "precond factor: a failed solve is not done again at a larger shift",
        "lammps_plugin/factor_preconditioner.cpp",
        "  if (shift_in_use() * SHIFT_RAISE > MAX_SHIFT * (1.0 + 1.0e-12)) return false;",
        "  return false;",
        [f"{T_FACTOR}::test_a_failed_factor_solve_is_done_again_at_a_larger_shift"],
    ),
    Defect(
        "factor_interface_not_told",
        "precond factor on several ranks: the owner of an atom that another rank's link touches"
        " is not told that its atom is an interface atom (with newton on it never sees the link)",
        FACTOR,
        "  sum_to_owners(touched.data());",
        "  (void) touched;",
        [T_FACTOR_MPI, T_FACTOR_4],
    ),
    Defect(
        "stability_ghost_sums_dropped",
        "pair sinter/coble's explicit stability check: the contacts another rank computes"
        " (newton on) are left out of an atom's sum",
        "lammps_plugin/pair_sinter_coble.cpp",
        "    if (newton_pair) comm->reverse_comm(this);",
        "    if (false) comm->reverse_comm(this);",
        ["tests/test_pair_stability.py::test_bound_of_an_atom_split_over_two_ranks"],
    ),
    Defect(
        "stability_tangential_weight",
        "pair sinter/coble's explicit stability check: the tangential coefficient counted once,"
        " not 3.5 times (rotation)",
        "lammps_plugin/explicit_stability.h",
        "  static constexpr double TANGENTIAL_WEIGHT = 3.5;",
        "  static constexpr double TANGENTIAL_WEIGHT = 1.0;",
        ["tests/test_pair_stability.py"],
    ),
    Defect(
        "factor_schur_sign",
        "precond factor on several ranks: the eliminated atoms' part is added to the interface's"
        " Schur complement instead of subtracted",
        "lammps_plugin/sparse_ldl.cpp",
        "            sab[r * B + c] -= va[r * B] * vb[c * B]",
        "            sab[r * B + c] += va[r * B] * vb[c * B]",
        [T_FACTOR_MPI],
    ),
    Defect(
        "factor_schur_own_blocks_dropped",
        "partial factorisation: the kept blocks' own entries of A (A_KK) are left out of their"
        " Schur complement",
        "lammps_plugin/sparse_ldl.cpp",
        "        for (int e = 0; e < BB; e++) sab[e] += a[e];",
        "",
        [T_FACTOR_MPI],
    ),
]
