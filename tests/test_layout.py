"""The size rule of the code base: no source file over 600 lines, no function over 120 lines.

Python functions are measured with :mod:`ast`; C++ functions of ``lammps_plugin/`` from the line
of their opening brace at namespace level to its closing brace (comments and strings cannot hold
unbalanced braces in this code base; the test would show it).
"""

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MAX_FILE = 600
MAX_FUNCTION = 120
PYTHON = sorted(p for d in ("python", "workflows", "tests") for p in (ROOT / d).rglob("*.py"))
CPP = sorted((ROOT / "lammps_plugin").glob("*.[ch]*"))


def _python_functions(path: Path):
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            yield node.name, node.lineno, node.end_lineno - node.lineno + 1


def _cpp_functions(path: Path):
    """(name, first line, lines) of each brace block that opens at depth 0 or inside a namespace."""
    depth, start, name, namespaces = 0, None, None, 0
    for k, line in enumerate(path.read_text().splitlines(), 1):
        code = re.sub(r"//.*", "", line)
        if re.match(r"\s*namespace\b.*\{", code) and depth == namespaces:
            namespaces += 1
            depth += 1
            continue
        for ch in code:
            if ch == "{":
                if depth == namespaces and start is None:
                    start, name = k, line.strip()[:60]
                depth += 1
            elif ch == "}":
                depth -= 1
                if depth < namespaces:
                    namespaces = depth
                if depth == namespaces and start is not None:
                    yield name, start, k - start + 1
                    start = None


def test_the_brace_counter_measures_a_hand_made_function(tmp_path):
    src = tmp_path / "x.cpp"
    src.write_text("namespace A {\nint f()\n{\n  if (1) {\n  }\n  return 0;\n}\n}\n")
    assert list(_cpp_functions(src)) == [("{", 3, 5)]


def test_no_source_file_is_longer_than_the_rule():
    long = [
        f"{p.relative_to(ROOT)}: {n}"
        for p in PYTHON + CPP
        if (n := len(p.read_text().splitlines())) > MAX_FILE
    ]
    assert not long, f"files over {MAX_FILE} lines: " + ", ".join(long)


def test_no_function_is_longer_than_the_rule():
    long = [
        f"{p.relative_to(ROOT)}:{line} {name} ({n} lines)"
        for p in PYTHON
        for name, line, n in _python_functions(p)
        if n > MAX_FUNCTION
    ]
    long += [
        f"{p.relative_to(ROOT)}:{line} {name} ({n} lines)"
        for p in CPP
        for name, line, n in _cpp_functions(p)
        if n > MAX_FUNCTION
    ]
    assert not long, f"functions over {MAX_FUNCTION} lines: " + "; ".join(long)
