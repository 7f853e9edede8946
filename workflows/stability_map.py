#!/usr/bin/env python
"""Study 'stability' of the sinternet report (thin wrapper of sinternet_studies).

    python workflows/stability_map.py [--fast] [--output report/]

Same as `sinternet report stability ...`: writes report/stability/ (CSV/JSON/PNG) and rewrites
report/index.md.
"""

from __future__ import annotations

import sys

import sinternet_studies as report

if __name__ == "__main__":
    sys.exit(report.main(["stability", *sys.argv[1:]]))
