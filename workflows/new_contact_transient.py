#!/usr/bin/env python
"""Study 'transient' of the sinternet report (thin wrapper of sinternet_studies).

    python workflows/new_contact_transient.py [--fast] [--output report/]

Same as `sinternet report transient ...`: writes report/transient/ (CSV/JSON/PNG) and rewrites
report/index.md.
"""

from __future__ import annotations

import sys

import sinternet_studies as report

if __name__ == "__main__":
    sys.exit(report.main(["transient", *sys.argv[1:]]))
