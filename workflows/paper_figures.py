#!/usr/bin/env python
"""Study 'paper' of the sinternet report (thin wrapper of sinternet_studies).

    python workflows/paper_figures.py [--fast] [--output report/] [--run runs/paper500]

Same as `sinternet report paper ...`: writes report/paper/ (CSV/JSON/PNG) and rewrites
report/index.md.
"""

from __future__ import annotations

import sys

import sinternet_studies as report

if __name__ == "__main__":
    sys.exit(report.main(["paper", *sys.argv[1:]]))
