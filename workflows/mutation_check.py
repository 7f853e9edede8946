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
   package and studies first on ``PYTHONPATH`` and the copy's plugin (``lmp`` and ``new_lammps`` load the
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
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))

from mutation_defects import DEFECTS, Defect  # noqa: E402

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
        # the copy's package and studies (workflows/sinternet_studies) before the installed ones
        first = [str(root / "python"), str(root / "workflows"), self.env.get("PYTHONPATH", "")]
        self.env["PYTHONPATH"] = os.pathsep.join(first)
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
