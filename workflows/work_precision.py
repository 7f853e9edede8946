#!/usr/bin/env python
"""Study 'work_precision' of the sinternet report (thin wrapper of sinternet_studies).

    python workflows/work_precision.py [--fast] [--output report/]

Same as `sinternet report work_precision ...`: writes report/work_precision/ (CSV/JSON/PNG) and rewrites
report/index.md.
"""

from __future__ import annotations

import sys

import sinternet_studies as report

if __name__ == "__main__":
    sys.exit(report.main(["work_precision", *sys.argv[1:]]))
