#!/usr/bin/env python
"""Fig. 7 and Fig. 8 of Wang & Chen from a run: dense re-runs around force-network events.

    python workflows/paper_fig78.py [RUN_DIR] [--top 3] [--frames 30] [--np 1]
    python workflows/paper_fig78.py --fast            # a 50-disc run made here, in seconds

RUN_DIR (default runs/paper500, the folder of `make run`) must be a finished `sinternet run`
(config.toml, dumps, restart files); it is analysed first if it has no network.h5.  The script
calls sinternet.refine.refine_events (the same as `sinternet refine RUN_DIR`): it finds the new
high forces (Fig. 7) and the decaying high-force chains (Fig. 8), re-runs a window of two coarse
frame intervals around each from the last restart file with dense dumps into
RUN_DIR/events/<kind>_<k>/, analyses each window and draws RUN_DIR/events/fig7_*.png and
fig8_*.png.  It prints the numbers a report section needs (times, forces, agreement with the
coarse frames) and writes them to RUN_DIR/events/fig78.json.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

from sinternet import refine
from sinternet.errors import UserError

FAST_DIR = Path("runs/fig78_fast")


def fast_run(folder: Path) -> Path:
    """A small explicit run of the 50-disc benchmark with events (2e4 s, 20 frames)."""
    from sinternet import config, driver, packing

    folder.mkdir(parents=True, exist_ok=True)
    data = folder / "random50.data"
    packing.write_data(packing.make_preset("random50", seed=0), data)
    cfg = config.config_from_dict(
        {"packing": {"data": str(data)}, "run": {"tend": 2.0e4, "mass": "auto", "frames": 20}},
        source=None,
    )
    run_dir = folder / "run"
    driver.run(cfg, run_dir, quiet=True, force=True)
    return run_dir


def lines(res: dict) -> list[str]:
    """The numbers of every event, one line each (what a report section prints)."""
    out = []
    figs = res.get("figures", {}).get("events", {})
    for ev in res["events"]:
        num = figs.get(ev["name"], {})
        b = num.get("bracket") or [float("nan")] * 2
        head = (
            f"{ev['name']:14s} coarse t = {ev['time']:.6g} s, window "
            f"{ev['window_times'][0]:.6g}..{ev['window_times'][1]:.6g} s, "
            f"{ev['dense_frames']} frames (every {num.get('dense_interval', float('nan')):.4g}"
            f" s, coarse {num.get('coarse_interval', float('nan')):.4g} s); event between "
            f"{b[0]:.6g} and {b[1]:.6g} s"
        )
        if ev["kind"] == "new_high":
            tail = (
                f"; |N_s| {num.get('abs_N_after', float('nan')):.3g} N after it (threshold "
                f"{num.get('threshold_after', float('nan')):.3g} N), peak "
                f"{num.get('abs_N_max', float('nan')):.3g} N"
                f"{', a new contact' if num.get('new_contact') else ''}"
            )
        else:
            tail = (
                f"; chain of {num.get('size')} particles, mean |N_s| "
                f"{num.get('mean_abs_N_event', float('nan')):.3g} -> "
                f"{num.get('mean_abs_N_end', float('nan')):.3g} N, "
                f"{100 * (num.get('still_high_end') or 0):.0f} % still high at the end, "
                f"{100 * (num.get('sign_flipped_end') or 0):.0f} % changed sign"
            )
        a = ev["agreement"]
        out.append(head + tail + f"; vs coarse: {a['dx_R']:.2g} R, {a['dN']:.2g} <|N_s|>")
    return out


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("run_dir", nargs="?", default="runs/paper500", help="run directory")
    p.add_argument("--top", type=int, default=refine.DEFAULT_TOP, help="events of each kind")
    p.add_argument(
        "--frames", type=int, default=refine.DEFAULT_FRAMES, help="dense frame intervals per window"
    )
    p.add_argument("--np", type=int, default=1, help="MPI ranks of each re-run")
    p.add_argument(
        "--fast",
        action="store_true",
        help=f"make a 50-disc run in {FAST_DIR} and refine it (top 1)",
    )
    args = p.parse_args(argv)
    try:
        run_dir = fast_run(FAST_DIR) if args.fast else Path(args.run_dir)
        if not (run_dir / "network.h5").exists() and (run_dir / "atoms.dump").exists():
            from sinternet.analyze import analyze_run

            print(f"analysing {run_dir} first")
            analyze_run(run_dir, run_dir / "network.h5", progress=False)
        res = refine.refine_events(
            run_dir, top=1 if args.fast else args.top, frames=args.frames, np=args.np, quiet=False
        )
    except UserError as exc:
        print(f"paper_fig78: error: {exc}", file=sys.stderr)
        return 2
    text = lines(res)
    print("\n".join(["Fig. 7/8 events:"] + ["  " + t for t in text]))
    out = Path(res["events_dir"]) / "fig78.json"
    out.write_text(json.dumps(refine.json_ready({"lines": text, **res}), indent=1) + "\n")
    print(f"numbers: {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
