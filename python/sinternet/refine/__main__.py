"""``python -m sinternet.refine SPEC.json``: the re-run worker under mpiexec (see rerun_window)."""

import sys

from sinternet.refine.reruns import worker_main

sys.exit(worker_main(sys.argv[1:]))
