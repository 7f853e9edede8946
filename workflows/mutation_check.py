"""Mutation check: how strong is the test suite?  Deliberate defects, one at a time.

Each defect is one textual replacement in one file (an exact snippet, or a regular expression,
that must occur exactly once: when the code moves the script stops and names the defect to
re-target).  For every defect the script, in a temporary copy of the repository (the files
``git ls-files`` lists):

1. applies the replacement,
2. rebuilds the plugin if a C++ file changed (cmake + ninja against the LAMMPS headers of the
   project's ``.venv``; every defect starts from a snapshot of one baseline build, so only the
   translation units the defect touches are recompiled),
3. runs the tests (the defect's targeted tests, or the whole suite) with the copy's Python
   package first on ``PYTHONPATH`` and the copy's plugin (``lmp`` and ``new_lammps`` load the
   plugin from ``sinternet.plugin_dir()``, which then points into the copy),
4. restores the file.

A baseline run (no defect) of the same tests comes first: every test it runs must pass, or
the table would mean nothing.  The result is a table defect -> failing tests -> caught?, as
Markdown on stdout and, with ``--output``, as JSON.  It runs on demand, not in CI (minutes to an
hour: ``doc/mutation_check.md`` has the command and the measured time).

Usage::

    .venv/bin/python workflows/mutation_check.py --list
    nice .venv/bin/python workflows/mutation_check.py --tests targeted --output mut.json
    .venv/bin/python workflows/mutation_check.py --only lever_arms_R --tests all
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
LAW = "lammps_plugin/sinter_law.h"
FIX = "lammps_plugin/fix_sinter_overdamped.cpp"
UNKNOWNS = "lammps_plugin/unknowns.cpp"
POLY = "python/sinternet/network/polygons.py"
ANALYZE = "python/sinternet/analyze.py"
STEP = "lammps_plugin/step_control.cpp"
RERUNS = "python/sinternet/refine/reruns.py"
YOUNG = "lammps_plugin/young_contacts.cpp"
EV = "tests/test_overdamped_events.py"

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
                f"its snippet in workflows/mutation_check.py"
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
        FIX,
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
        "if (ab2 && vprev[i][NPREV - 1] != 0.0) {",
        "if (false && ab2 && vprev[i][NPREV - 1] != 0.0) {",
        [f"{OD}::test_two_particles_closed_form", "tests/test_overdamped_3d.py"],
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
        "if (rn <= tol * last_bnorm) break;",
        "if (rn <= tol * last_bnorm || it >= 1) break;",
        [
            "tests/test_overdamped_young.py::test_young_free_pair_is_exact_at_any_step",
            "tests/test_overdamped_young.py::test_young_contact_in_a_hinge",
            f"{EV}::test_fast_closing_gap_forms_its_contact",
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
]


# ----------------------------------------------------------------------------- the copy


def tracked_files(repo: Path) -> list[str]:
    # (tracked files and new ones not yet committed, as in the working tree)
    out = subprocess.run(
        ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
        cwd=repo,
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    return [p for p in out.split("\0") if p]


def copy_repo(repo: Path, dest: Path) -> None:
    """The tracked files of ``repo`` (as they are in the working tree) into ``dest``."""
    for rel in tracked_files(repo):
        src = repo / rel
        if not src.is_file():
            continue
        (dest / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(src, dest / rel)


def sh(
    cmd: list[str],
    cwd: Path,
    env: dict | None = None,
    timeout: float | None = None,
    check: bool = True,
) -> subprocess.CompletedProcess:
    proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    if check and proc.returncode != 0:
        raise SystemExit(
            f"mutation_check: error: {' '.join(map(str, cmd))} failed "
            f"({proc.returncode}):\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
        )
    return proc


class Workspace:
    """The temporary copy, its plugin build, and how tests run in it."""

    def __init__(self, root: Path, python: Path):
        self.root = root
        self.python = python
        self.build = root / "build_mut"
        self.snapshot = root / "build_base"
        self.libdir = root / "python" / "sinternet" / "lib"
        self.env = dict(os.environ)
        self.env["PYTHONPATH"] = str(root / "python") + os.pathsep + self.env.get("PYTHONPATH", "")
        self.env.setdefault("OMP_NUM_THREADS", "1")

    def configure(self) -> None:
        sh(
            [
                "cmake",
                "-S",
                str(self.root),
                "-B",
                str(self.build),
                "-G",
                "Ninja",
                "-DCMAKE_BUILD_TYPE=Release",
                f"-DPython3_EXECUTABLE={self.python}",
            ],
            self.root,
        )

    def compile(self) -> bool:
        proc = sh(["cmake", "--build", str(self.build), "--parallel", "2"], self.root, check=False)
        if proc.returncode != 0:
            print(proc.stdout[-3000:], proc.stderr[-3000:], file=sys.stderr)
            return False
        self.libdir.mkdir(parents=True, exist_ok=True)
        shutil.copy2(self.build / "sinternetplugin.so", self.libdir / "sinternetplugin.so")
        return True

    def save_baseline_build(self) -> None:
        shutil.copytree(self.build, self.snapshot, symlinks=True)

    def restore_baseline_build(self) -> None:
        """The build directory as after the baseline build (same path, same mtimes), so that
        only what a defect touches recompiles."""
        shutil.rmtree(self.build)
        shutil.copytree(self.snapshot, self.build, symlinks=True)

    def check_plugin_location(self) -> None:
        code = "import sinternet; print(sinternet.plugin_path())"
        out = sh([str(self.python), "-c", code], self.root, env=self.env).stdout.strip()
        if not Path(out).resolve().is_relative_to(self.root.resolve()):
            raise SystemExit(
                f"mutation_check: error: the tests would load the plugin {out}, "
                f"not the copy's (is sinternet installed in editable mode?)"
            )

    def pytest(self, tests: list[str], timeout: float) -> tuple[set[str], set[str], float, str]:
        """Run ``tests``: (failed node ids, passed node ids, seconds, tail of the output)."""
        cmd = [
            str(self.python),
            "-m",
            "pytest",
            "-q",
            "-rfE",
            "-p",
            "no:cacheprovider",
            "-o",
            "addopts=",
            "--junitxml",
            str(self.root / "junit.xml"),
            *tests,
        ]
        t0 = time.perf_counter()
        try:
            proc = subprocess.run(
                cmd, cwd=self.root, env=self.env, capture_output=True, text=True, timeout=timeout
            )
            out = proc.stdout + proc.stderr
        except subprocess.TimeoutExpired as exc:
            out = f"TIMEOUT after {timeout} s\n{exc.stdout or ''}"
            return {"(timeout)"}, set(), time.perf_counter() - t0, out[-2000:]
        elapsed = time.perf_counter() - t0
        failed, passed = parse_junit(self.root / "junit.xml")
        if proc.returncode not in (0, 1) and not failed:
            failed = {f"(pytest exit {proc.returncode})"}
        return failed, passed, elapsed, out[-2000:]


def parse_junit(path: Path) -> tuple[set[str], set[str]]:
    """Failed (failure or error) and passed test ids of a junit XML report."""
    import xml.etree.ElementTree as ET

    failed, passed = set(), set()
    if not path.exists():
        return failed, passed
    for case in ET.parse(path).getroot().iter("testcase"):
        name = f"{case.get('classname', '')}::{case.get('name', '')}"
        if case.find("failure") is not None or case.find("error") is not None:
            failed.add(name)
        elif case.find("skipped") is None:
            passed.add(name)
    path.unlink()
    return failed, passed


# ----------------------------------------------------------------------------- the check


def run_check(
    defects: list[Defect], mode: str, keep: bool, timeout: float, override: list[str] | None = None
) -> dict:
    python = REPO / ".venv" / "bin" / "python"
    if not python.exists():
        raise SystemExit("mutation_check: error: no .venv in the repository: run 'make setup'")
    t_start = time.perf_counter()
    tmp = Path(tempfile.mkdtemp(prefix="sinternet-mut-"))
    ws = Workspace(tmp, python)
    results = []
    try:
        copy_repo(REPO, tmp)
        originals = {d.path: (tmp / d.path).read_text() for d in defects}
        for d in defects:  # every target must be found before anything is run
            d.apply(originals[d.path])
        t0 = time.perf_counter()
        ws.configure()
        if not ws.compile():
            raise SystemExit("mutation_check: error: the unmodified plugin does not build")
        ws.save_baseline_build()
        build_base = time.perf_counter() - t0
        ws.check_plugin_location()
        if override:
            tests_of = lambda d: list(override)
        elif mode == "all":
            tests_of = lambda d: ["tests"]
        else:
            tests_of = lambda d: d.tests
        union = sorted({t for d in defects for t in tests_of(d)})
        print(f"baseline: {len(union)} test targets (build {build_base:.0f} s)", flush=True)
        failed, passed, secs, tail = ws.pytest(union, timeout)
        if failed:
            raise SystemExit(
                f"mutation_check: error: the baseline fails {sorted(failed)}; fix "
                f"the tests first\n{tail}"
            )
        baseline = {"tests_passed": len(passed), "seconds": secs, "build_seconds": build_base}
        print(f"baseline: {len(passed)} tests pass ({secs:.0f} s)", flush=True)
        for d in defects:
            t0 = time.perf_counter()
            target = tmp / d.path
            stat = target.stat()
            target.write_text(d.apply(originals[d.path]))
            cxx = d.path.startswith("lammps_plugin/")
            try:
                built = ws.compile() if cxx else True
                build_s = time.perf_counter() - t0
                if built:
                    failed, passed, secs, tail = ws.pytest(tests_of(d), timeout)
                else:
                    failed, passed, secs, tail = {"(build failed)"}, set(), 0.0, ""
            finally:
                target.write_text(originals[d.path])
                os.utime(target, ns=(stat.st_atime_ns, stat.st_mtime_ns))
                if cxx:
                    ws.restore_baseline_build()
                    shutil.copy2(
                        ws.snapshot / "sinternetplugin.so", ws.libdir / "sinternetplugin.so"
                    )
            caught = bool(failed) and built
            results.append(
                {
                    "name": d.name,
                    "what": d.what,
                    "file": d.path,
                    "tests": tests_of(d),
                    "failed": sorted(failed),
                    "passed": len(passed),
                    "caught": caught,
                    "built": built,
                    "build_seconds": build_s,
                    "test_seconds": secs,
                }
            )
            print(
                f"{d.name}: {'CAUGHT' if caught else 'NOT CAUGHT'} by {len(failed)} "
                f"({secs:.0f} s tests, {build_s:.0f} s build)",
                flush=True,
            )
            if not caught:
                print(tail, flush=True)
    finally:
        if keep:
            print(f"(kept {tmp})")
        else:
            shutil.rmtree(tmp, ignore_errors=True)
    return {
        "mode": "given" if override else mode,
        "baseline": baseline,
        "defects": results,
        "total_seconds": time.perf_counter() - t_start,
    }


def short(node: str) -> str:
    """``tests.test_x::test_y[p]`` -> ``test_x::test_y[p]``."""
    return node.replace("tests.", "", 1)


def markdown(report: dict) -> str:
    rows = ["| defect | file | failing tests | caught |", "|---|---|---|---|"]
    for r in report["defects"]:
        fails = ", ".join(f"`{short(t)}`" for t in r["failed"]) or "none"
        what = r["what"].replace("|", "\\|")
        rows.append(
            f"| `{r['name']}`: {what} | `{r['file'].split('/')[-1]}` | {fails} "
            f"| {'yes' if r['caught'] else '**no**'} |"
        )
    n = sum(r["caught"] for r in report["defects"])
    rows.append("")
    rows.append(
        f"{n} of {len(report['defects'])} defects caught ({report['mode']} tests); "
        f"the check took {report['total_seconds'] / 60:.1f} min."
    )
    return "\n".join(rows)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--list", action="store_true", help="list the defects and exit")
    ap.add_argument(
        "--only", action="append", metavar="NAME", help="run only this defect (repeatable)"
    )
    ap.add_argument(
        "--tests",
        choices=["targeted", "all"],
        default="targeted",
        help="each defect's targeted tests (default) or the whole suite",
    )
    ap.add_argument(
        "--test",
        action="append",
        metavar="NODEID",
        dest="override",
        help="run these tests (pytest node ids, repeatable) for every defect instead "
        "(e.g. to see whether older tests catch a defect too)",
    )
    ap.add_argument("--output", type=Path, help="write the results as JSON here")
    ap.add_argument("--keep", action="store_true", help="keep the temporary copy")
    ap.add_argument(
        "--timeout",
        type=float,
        default=1800.0,
        help="seconds allowed per pytest run (default 1800)",
    )
    args = ap.parse_args(argv)
    if args.list:
        bad = 0
        for d in DEFECTS:
            path = REPO / d.path
            n = d.hits(path.read_text()) if path.exists() else 0
            bad += n != 1
            state = "target ok" if n == 1 else f"TARGET FOUND {n} TIMES: re-target it"
            print(f"{d.name:26s} {d.path}: {d.what}\n{'':26s} {state}; tests: {' '.join(d.tests)}")
        return 1 if bad else 0
    defects = DEFECTS
    if args.only:
        names = {d.name for d in DEFECTS}
        bad = [n for n in args.only if n not in names]
        if bad:
            raise SystemExit(f"mutation_check: error: unknown defect(s) {bad}; see --list")
        defects = [d for d in DEFECTS if d.name in args.only]
    report = run_check(defects, args.tests, args.keep, args.timeout, args.override)
    print(markdown(report))
    if args.output:
        args.output.write_text(json.dumps(report, indent=2) + "\n")
    return 0 if all(r["caught"] for r in report["defects"]) else 1


if __name__ == "__main__":
    sys.exit(main())
