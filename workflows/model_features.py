#!/usr/bin/env python
"""Study 'features' of the sinternet report (thin wrapper of sinternet_studies).

    python workflows/model_features.py [--fast] [--output report/]

Same as `sinternet report features ...`: writes report/features/ (CSV/JSON/PNG) and rewrites
report/index.md.
"""

from __future__ import annotations

import sys

import sinternet_studies as report

if __name__ == "__main__":
    sys.exit(report.main(["features", *sys.argv[1:]]))
