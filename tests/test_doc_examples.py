"""The docs cannot drift: every example of README.md and doc/*.md runs, and the reference pages
list what the code defines.

Examples are fenced code blocks. Their language says how they run:

* ``sh``: with bash (``set -euo pipefail``), the venv's ``bin`` first on ``PATH``;
* ``python``: with this interpreter;
* ``lammps``: as an input script of ``lmp -in``;
* ``toml``: validated as a run configuration (``sinternet.config.config_from_dict``);
* ``text``: a syntax summary or output, not run.

A block right after a line ``<!-- not run: REASON -->`` is not run. The blocks of one page run in
order in one temporary folder (which has ``inputs/`` of the repository), so a later block can use
the files of an earlier one.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md"] + sorted((ROOT / "doc").glob("*.md"))
RUNNABLE = {"sh", "python", "lammps", "toml"}
NOT_RUN = re.compile(r"<!--\s*not run:\s*(\S.*?)\s*-->")
FENCE = re.compile(r"^```(\S*)\s*$")


@dataclasses.dataclass
class Block:
    page: Path
    line: int
    lang: str
    text: str
    skip_reason: str | None


def code_blocks(page: Path) -> list[Block]:
    """The fenced code blocks of a markdown page, with the line where each starts."""
    lines = page.read_text().splitlines()
    blocks, k = [], 0
    while k < len(lines):
        m = FENCE.match(lines[k])
        if not m:
            k += 1
            continue
        start, lang = k, m.group(1)
        body = []
        k += 1
        while k < len(lines) and not lines[k].startswith("```"):
            body.append(lines[k])
            k += 1
        prev = lines[start - 1] if start > 0 else ""
        skip = NOT_RUN.search(prev)
        blocks.append(
            Block(page, start + 1, lang, "\n".join(body) + "\n", skip.group(1) if skip else None)
        )
        k += 1
    return blocks


def test_the_block_parser_reads_languages_and_markers(tmp_path):
    page = tmp_path / "p.md"
    page.write_text(
        "intro\n```sh\necho 1\n```\n<!-- not run: too long -->\n```python\nx = 1\n```\n"
        "```text\nsyntax\n```\n"
    )
    blocks = code_blocks(page)
    assert [(b.lang, b.line, b.skip_reason) for b in blocks] == [
        ("sh", 2, None),
        ("python", 6, "too long"),
        ("text", 9, None),
    ]
    assert blocks[0].text == "echo 1\n"


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PATH"] = str(Path(sys.executable).parent) + os.pathsep + env.get("PATH", "")
    env.setdefault("OMP_NUM_THREADS", "1")
    return env


def _run_block(block: Block, cwd: Path) -> None:
    where = f"{block.page.relative_to(ROOT)}:{block.line}"
    if block.lang == "toml":
        from sinternet.config import config_from_dict, tomllib

        config_from_dict(tomllib.loads(block.text), source=None, check_files=False)
        return
    if block.lang == "sh":
        cmd = ["bash", "-c", "set -euo pipefail\n" + block.text]
    elif block.lang == "python":
        cmd = [sys.executable, "-c", block.text]
    else:  # lammps
        script = cwd / f"example_{block.line}.lmp"
        script.write_text(block.text)
        cmd = ["lmp", "-in", script.name, "-log", "none", "-screen", "none"]
    proc = subprocess.run(cmd, cwd=cwd, env=_env(), capture_output=True, text=True, timeout=600)
    if proc.returncode != 0:
        tail = textwrap.indent((proc.stdout + proc.stderr)[-3000:], "    ")
        pytest.fail(
            f"the example at {where} ({block.lang}) failed with exit status "
            f"{proc.returncode}:\n{tail}"
        )


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_examples_of_the_page_run(page, tmp_path):
    blocks = code_blocks(page)
    unknown = [
        f"{page.name}:{b.line} ```{b.lang}" for b in blocks if b.lang not in RUNNABLE | {"text"}
    ]
    assert not unknown, (
        "give every code block a language (sh, python, lammps, toml or text): " + ", ".join(unknown)
    )
    (tmp_path / "inputs").symlink_to(ROOT / "inputs")
    ran = 0
    for block in blocks:
        if block.lang in RUNNABLE and block.skip_reason is None:
            _run_block(block, tmp_path)
            ran += 1
    if not ran:
        pytest.skip(f"{page.name} has no runnable example")


def _subparsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    for action in parser._actions:  # argparse keeps its subcommands only here
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}


def test_the_cli_reference_names_every_option():
    from sinternet.cli import build_parser

    text = (ROOT / "doc" / "cli.md").read_text()
    missing = []
    for name, sub in _subparsers(build_parser()).items():
        section = text.split(f"## `sinternet {name}`", 1)
        if len(section) < 2:
            missing.append(f"section for `sinternet {name}`")
            continue
        body = section[1].split("\n## ", 1)[0]
        for action in sub._actions:
            for opt in action.option_strings:
                if opt.startswith("--") and opt != "--help" and f"`{opt}" not in body:
                    missing.append(f"sinternet {name} {opt}")
    assert not missing, "doc/cli.md does not document: " + ", ".join(missing)


def _config_defaults() -> dict[tuple[str, str], object]:
    from sinternet import config

    out = {}
    for table, cls in (
        ("packing", config.PackingConfig),
        ("material", config.MaterialConfig),
        ("run", config.RunConfig),
    ):
        for f in dataclasses.fields(cls):
            out[(table, f.name)] = f.default
    return out


def _same(doc_value: str, default: object) -> bool:
    doc_value = doc_value.strip("`")
    if isinstance(default, str):
        return doc_value == f'"{default}"'
    if isinstance(default, (int, float)) and not isinstance(default, bool):
        try:
            return float(doc_value) == float(default)
        except ValueError:
            return False
    return False


def test_the_config_reference_lists_every_key_with_its_default():
    text = (ROOT / "doc" / "config.md").read_text()
    rows = {}
    table = None
    for line in text.splitlines():
        m = re.match(r"## `\[(\w+)\]`", line)
        if m:
            table = m.group(1)
        m = re.match(r"\| `(\w+)` \| ([^|]+) \|", line)
        if m and table:
            rows[(table, m.group(1))] = m.group(2).strip()
    problems = []
    for key, default in _config_defaults().items():
        if key not in rows:
            problems.append(f"[{key[0]}] {key[1]} is missing")
        elif default is not None and default != "" and not _same(rows[key], default):
            problems.append(f"[{key[0]}] {key[1]}: doc says {rows[key]}, the config {default!r}")
    extra = sorted(set(rows) - set(_config_defaults()))
    problems += [f"[{t}] {k} is documented but not a config key" for t, k in extra]
    assert not problems, "doc/config.md: " + "; ".join(problems)


def _index_variables(path: Path) -> dict[str, str]:
    out = {}
    for line in path.read_text().splitlines():
        m = re.match(r"variable\s+(\w+)\s+index\s+(\S+)", line)
        if m:
            out[m.group(1)] = m.group(2)
    return out


#: in.sinter variables that carry a config default (the rest, e.g. tend or mass, need concrete
#: values for `lmp` where the config has "auto" or a whole-run default).
SHARED = {
    "dt": ("run", "dt"),
    "integrator": ("run", "integrator"),
    "frames": ("run", "frames"),
    "od_tol": ("run", "od_tol"),
    "od_adaptive": ("run", "od_adaptive"),
    "od_hfloor": ("run", "od_hfloor"),
    "od_events": ("run", "od_events"),
    "od_precond": ("run", "od_precond"),
    "temperature": ("material", "temperature"),
    "eta": ("material", "eta"),
    "dDb0": ("material", "dDb0"),
    "Qb": ("material", "Qb"),
    "gamma": ("material", "gamma"),
    "omega": ("material", "omega"),
}


def test_in_sinter_defaults_agree_with_the_config():
    variables = _index_variables(ROOT / "inputs" / "in.sinter")
    defaults = _config_defaults()
    wrong = []
    for var, key in SHARED.items():
        default = defaults[key]
        value = variables.get(var)
        ok = (
            value == default
            if isinstance(default, str)
            else (value is not None and float(value) == float(default))
        )
        if not ok:
            wrong.append(f"{var} = {value} (config [{key[0]}] {key[1]} = {default!r})")
    assert not wrong, "inputs/in.sinter disagrees with sinternet.config: " + "; ".join(wrong)


def test_the_example_config_states_the_defaults():
    from sinternet.config import tomllib

    raw = tomllib.loads((ROOT / "inputs" / "paper500.toml").read_text())
    defaults = _config_defaults()
    wrong = [
        f"[{t}] {k} = {v!r} (default {defaults[(t, k)]!r})"
        for t, table in raw.items()
        for k, v in table.items()
        if v != defaults[(t, k)]
    ]
    assert not wrong, "inputs/paper500.toml says it shows the defaults, but: " + "; ".join(wrong)
