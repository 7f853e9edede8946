"""The Examples of the package's docstrings run (doctest), so they cannot drift."""

from __future__ import annotations

import doctest
import importlib
import pkgutil

import pytest

import sinternet

MODULES = sorted(
    m.name
    for m in pkgutil.walk_packages(sinternet.__path__, "sinternet.")
    if not m.name.endswith("__main__")
)
WITH_EXAMPLES = [
    name
    for name in MODULES
    if ">>>" in (importlib.util.find_spec(name).loader.get_source(name) or "")
]


def test_some_modules_have_examples():
    assert {"sinternet.geometry", "sinternet.refine.reruns"} <= set(WITH_EXAMPLES)


@pytest.mark.parametrize("name", WITH_EXAMPLES)
def test_module_examples_run(name):
    failures, tried = doctest.testmod(importlib.import_module(name))
    assert tried > 0 and failures == 0
