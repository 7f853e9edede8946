"""Tables and the figure of the robustness study (:mod:`sinternet_studies.robustness`)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from sinternet_studies.common import fmt, md_table
from sinternet_studies.robustness import (
    FAILS,
    HOLDS,
    INTEGRATORS,
    NOT_TESTED,
    Settings,
    across_necks,
)


def _cell(r: Mapping[str, Any] | None) -> str:
    if r is None:
        return "not run"
    text = f"**{r['verdict']}**"
    if r["not_tested"]:
        text += f" ({r['not_tested']} not tested)"
    if r["n_finite"]:
        text += (
            f"; median {fmt(r['median'])}, IQR [{fmt(r['q25'])}, {fmt(r['q75'])}], "
            f"range [{fmt(r['min'])}, {fmt(r['max'])}]"
        )
    return text


def robustness_markdown(rows: Sequence[Mapping[str, Any]], st: Settings) -> str:
    """The table: one row per claim and integrator, one column per neck state."""
    dep = across_necks(rows)
    keys = list(dict.fromkeys(r["key"] for r in rows))
    body = []
    for key in keys:
        for integ in INTEGRATORS:
            rs = {r["necks"]: r for r in rows if r["key"] == key and r["integrator"] == integ}
            if not rs:
                continue
            proto = next(iter(rs.values()))
            body.append(
                [
                    proto["claim"].replace("|", "\\|"),
                    proto["figure"],
                    f"{proto['measure_name']} (threshold {fmt(proto['threshold'])})".replace(
                        "|", "\\|"
                    ),
                    integ,
                ]
                + [_cell(rs.get(s.name)).replace("|", "\\|") for s in st.necks]
                + [dep[(key, integ)]]
            )
    return md_table(
        ["claim", "paper figure", "measure", "integrator"]
        + [f"necks {s.label()}" for s in st.necks]
        + ["across neck states"],
        body,
    )


_COLOURS = {HOLDS: "#2ca02c", FAILS: "#d62728", NOT_TESTED: "#7f7f7f"}


def robustness_figure(records: Sequence[Mapping[str, Any]], st: Settings, path: str | Path) -> Path:
    """One panel per claim (at the high-force threshold 1 <|N_s|>): its measure in every seed,
    per neck state and integrator.

    Points are coloured by the seed's verdict (green holds, red fails, grey not tested) and
    the threshold is dashed; measures that are undefined in a seed are not drawn.
    """
    from sinternet import plots

    keys: dict[str, Mapping[str, Any]] = {}
    for r in records:
        for c in r.get("claims", []):
            if c["key"].partition("@")[2] in ("", "1") or c["key"].startswith("force@"):
                if math.isfinite(c["threshold"]):
                    keys.setdefault(c["key"], c)
    groups = [(s, i) for s in st.necks for i in INTEGRATORS if st.seeds.get(i)]
    ncol = min(4, max(1, len(keys)))
    nrow = max(1, math.ceil(len(keys) / ncol))
    fig, axes = plots.plt.subplots(nrow, ncol, figsize=(4.2 * ncol, 3.3 * nrow), squeeze=False)
    for ax, (key, proto) in zip(axes.flat, keys.items()):
        positive = []
        for g, (necks, integ) in enumerate(groups):
            sel = [r for r in records if r["necks"] == necks.name and r["integrator"] == integ]
            for q, r in enumerate(sel):
                c = next((c for c in r.get("claims", []) if c["key"] == key), None)
                if c is None or not math.isfinite(c["measure"]):
                    continue
                positive.append(c["measure"] > 0)
                x = g + 0.5 * (q + 0.5) / max(1, len(sel)) - 0.25
                ax.plot(x, c["measure"], "o", ms=4, color=_COLOURS[c["class"]])
        ax.axhline(proto["threshold"], color="k", ls="--", lw=0.8)
        if proto.get("log") and positive and all(positive):
            ax.set_yscale("log")
        ax.set_xlim(-0.5, len(groups) - 0.5)
        ax.set_xticks(range(len(groups)))
        ax.set_xticklabels([f"{n.name}\n{i}" for n, i in groups], fontsize=7)
        ax.set_title(f"{proto['figure']}:\n{proto['measure_name']}", fontsize=8)
        ax.grid(True, alpha=0.3)
    for cls, colour in _COLOURS.items():
        axes.flat[0].plot([], [], "o", color=colour, label=cls)
    axes.flat[0].legend(fontsize=7, title="verdict of the seed", title_fontsize=7)
    for ax in list(axes.flat)[len(keys) :]:
        ax.axis("off")
    return plots.save(fig, path)


def section(md: str, st: Settings, out: Mapping[str, Any], png: Path, folder: Path) -> str:
    """The Markdown section of the study: settings, the table, the figure, wall times."""
    layer = f"{st.preset}" + (f" with {st.n} discs" if st.n else "")
    seeds = ", ".join(f"seeds {', '.join(map(str, v))} with {k}" for k, v in st.seeds.items())
    failed = [r for r in out["records"] if r.get("status") != "complete"]
    try:
        rel = png.resolve().relative_to(folder.parent.resolve())
    except ValueError:
        rel = png.resolve()
    L = [
        "## Robustness over packings",
        "",
        f"The claims of Fig. 3-9 evaluated on many layers: {layer}, {seeds}, to "
        f"t = {st.tend:g} s with a frame every {st.frame_dt:g} s, for the neck states "
        + "; ".join(s.label() for s in st.necks)
        + '. A verdict is "holds in k of n seeds"; '
        "the spread is that of the measure the verdict compares with its threshold "
        "(median, interquartile range, range over the seeds where it is defined). Not tested: "
        "the run could not decide the claim (or failed). Rows that need the 50-particle "
        "benchmarks (Fig. 1, 2) or refined windows (`sinternet refine`: Fig. 6 dense, 7, 8) "
        "are not stated here (the paper study has them for one layer).",
        "",
    ]
    for s in st.necks:
        recs = [r for r in out["records"] if r["necks"] == s.name and r.get("packing")]
        if recs:
            c = [r["packing"]["contacts"] for r in recs]
            lo = min(r["packing"]["overlap_over_Rp"]["min"] for r in recs)
            hi = max(r["packing"]["overlap_over_Rp"]["max"] for r in recs)
            L.append(
                f"- necks {s.name}: {min(c)}-{max(c)} initial contacts, overlaps "
                f"{fmt(lo)}-{fmt(hi)} R_p over the seeds"
            )
    L += [
        "",
        md,
        "",
        f"![robustness]({rel})",
        "",
        f"Wall time: runs {out['run_wall_total']:.0f} s, analysis {out['analysis_wall_total']:.0f}"
        f" s, the study {out['seconds']:.0f} s (cached runs cost nothing).",
    ]
    if out.get("pending"):
        L += [
            "",
            "Pending (no finished run yet, left out of the counts): "
            + "; ".join(f"{r['necks']}/{r['integrator']}/seed {r['seed']}" for r in out["pending"]),
        ]
    if failed:
        L += [
            "",
            "Failed runs: "
            + "; ".join(
                f"{r['necks']}/{r['integrator']}/seed {r['seed']}: {r['error']}" for r in failed
            ),
        ]
    return "\n".join(L)
