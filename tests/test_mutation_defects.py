"""The mutation check's defects (workflows/mutation_defects.py) stay aimed: every target occurs
exactly once in its file and every test it names exists, so that a refactor that moves a
target is found by the suite, not by the next mutation run (two defects lost their targets
that way: `ab2_to_euler` and `factor_kept_over_new_positions`)."""

from __future__ import annotations

import importlib
import re
import sys

from runtools import REPO


def test_every_defect_target_occurs_once_and_its_tests_exist():
    sys.path.insert(0, str(REPO / "workflows"))
    try:
        defects = importlib.import_module("mutation_defects").DEFECTS
    finally:
        sys.path.remove(str(REPO / "workflows"))
    assert len({d.name for d in defects}) == len(defects)
    lost, missing = [], []
    for d in defects:
        if d.hits((REPO / d.path).read_text()) != 1:
            lost.append(d.name)
        for node in d.tests:
            path, _, name = node.partition("::")
            if not (REPO / path).exists():
                missing.append(node)
            elif name and not re.search(
                rf"^def {re.escape(name.split('[')[0])}\(", (REPO / path).read_text(), re.M
            ):
                missing.append(node)
    assert not lost, f"defects whose target is not found exactly once: {lost}"
    assert not missing, f"tests named by defects that do not exist: {missing}"
