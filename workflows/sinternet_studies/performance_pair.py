"""Section (a) of study ``performance``: pair throughput, ``sinter/coble`` against ``granular``.

From ``bench_pair.json``: the two styles' throughput and their ratio, the wall time per
particle-step as the system grows, the speed-up on more ranks and a figure of the cost per
particle-step against N.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from sinternet_studies.common import fmt, md_table
from sinternet_studies.results import BenchmarkLayoutError, need, positive

#: Labels of the two pair styles of ``bench_pair.json`` (its keys -> the style names).
PAIR_STYLES = {"sinter": "sinter/coble", "granular": "granular"}


def pair_rows(data: Mapping[str, Any], where: str = "bench_pair.json") -> list[dict[str, Any]]:
    """One row per (discs, ranks) of ``bench_pair.json``, recomputed from the raw timings.

    Parameters
    ----------
    data : mapping
        The parsed ``bench_pair.json`` (``{"results": [{"atoms", "ranks", "steps", "sinter":
        {...}, "granular": {...}}, ...]}``, each style with ``atoms``, ``steps``, ``loop_s`` and
        ``pair_s``).
    where : str
        Name of the file in error messages.

    Returns
    -------
    list of dict
        Per style ``<style>_Mps`` (Matom-step/s of the whole run loop), ``<style>_pair_Mps``
        (of the Pair section alone), ``<style>_ns`` (wall ns per particle-step), and
        ``ratio`` / ``ratio_pair``: the throughput of sinter/coble over that of granular
        (> 1: sinter/coble is faster); sorted by discs, then ranks.

    Raises
    ------
    BenchmarkLayoutError
        When a field is missing or not a positive number.
    """
    results = need(data, "results", where)
    if not isinstance(results, list) or not results:
        raise BenchmarkLayoutError(f"{where}: 'results' is not a non-empty list")
    rows = []
    for k, res in enumerate(results):
        w = f"{where} results[{k}]"
        row: dict[str, Any] = {
            "atoms": int(positive(res, "atoms", w)),
            "ranks": int(positive(res, "ranks", w)),
            "steps": int(positive(res, "steps", w)),
        }
        for key in PAIR_STYLES:
            st = need(res, key, w)
            particle_steps = positive(st, "atoms", f"{w}.{key}") * positive(
                st, "steps", f"{w}.{key}"
            )
            loop, pair = positive(st, "loop_s", f"{w}.{key}"), positive(st, "pair_s", f"{w}.{key}")
            row[f"{key}_loop_s"] = loop
            row[f"{key}_pair_s"] = pair
            row[f"{key}_Mps"] = particle_steps / loop / 1e6
            row[f"{key}_pair_Mps"] = particle_steps / pair / 1e6
            row[f"{key}_ns"] = loop / particle_steps * 1e9
        row["ratio"] = row["sinter_Mps"] / row["granular_Mps"]
        row["ratio_pair"] = row["sinter_pair_Mps"] / row["granular_pair_Mps"]
        rows.append(row)
    return sorted(rows, key=lambda r: (r["atoms"], r["ranks"]))


def pair_speedups(rows: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Speed-up of each pair style on more ranks over its 1-rank (fewest-rank) run, per size.

    Parameters
    ----------
    rows : sequence of dict
        Output of :func:`pair_rows`.

    Returns
    -------
    list of dict
        ``atoms``, ``ranks``, ``base_ranks`` and per style ``<style>_speedup`` (throughput on
        ``ranks`` over throughput on ``base_ranks``), for every size with more than one rank
        count.
    """
    out = []
    for n in sorted({r["atoms"] for r in rows}):
        same = sorted((r for r in rows if r["atoms"] == n), key=lambda r: r["ranks"])
        base = same[0]
        for r in same[1:]:
            out.append(
                {
                    "atoms": n,
                    "ranks": r["ranks"],
                    "base_ranks": base["ranks"],
                    **{f"{k}_speedup": r[f"{k}_Mps"] / base[f"{k}_Mps"] for k in PAIR_STYLES},
                }
            )
    return out


def pair_cost_figure(rows: Sequence[Mapping[str, Any]], path: Path) -> Path:
    """Wall time per particle-step against the number of discs (log x), per style and ranks.

    Parameters
    ----------
    rows : sequence of dict
        Output of :func:`pair_rows`.
    path : Path
        The PNG to write.

    Returns
    -------
    Path
        ``path``.
    """
    from sinternet import plots

    fig, ax = plots.plt.subplots(figsize=(6.0, 4.2))
    ranks = sorted({r["ranks"] for r in rows})
    styles = ("-", "--", ":", "-.")
    for c, (key, label) in enumerate(PAIR_STYLES.items()):
        for q, nr in enumerate(ranks):
            sel = sorted((r for r in rows if r["ranks"] == nr), key=lambda r: r["atoms"])
            ax.plot(
                [r["atoms"] for r in sel],
                [r[f"{key}_ns"] for r in sel],
                styles[q % len(styles)],
                marker="o",
                color=f"C{c}",
                label=f"{label}, {nr} rank{'s' if nr > 1 else ''}",
            )
    ax.set_xscale("log")
    ax.set_ylim(bottom=0)
    ax.set_xlabel("discs N")
    ax.set_ylabel("wall time per particle-step (ns)")
    ax.set_title("cost per particle-step as the system grows (bench_pair)", fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    return plots.save(fig, path)


def section_pair(
    rows: Sequence[Mapping[str, Any]], speedups: Sequence[Mapping[str, Any]], figure: str | None
) -> list[str]:
    """The Markdown of section (a) from :func:`pair_rows` and :func:`pair_speedups`."""
    L = [
        "Both styles on the same jittered triangular patch of discs in contact, same neighbor "
        "settings, `fix nve/sphere` + `fix enforce2d`, timed alternately in one run of the "
        "benchmark. Throughput: particle-steps per second of the run loop (LAMMPS 'Loop time'); "
        "ratio: throughput of sinter/coble over that of granular (> 1: sinter/coble is faster), "
        "for the whole loop and for the Pair section alone.",
        "",
        md_table(
            [
                "discs",
                "ranks",
                "steps",
                "sinter/coble (Matom-step/s)",
                "granular (Matom-step/s)",
                "ratio sinter/coble : granular",
                "ratio, Pair section only",
                "sinter/coble (ns / particle-step)",
                "granular (ns / particle-step)",
            ],
            [
                [
                    str(r["atoms"]),
                    str(r["ranks"]),
                    str(r["steps"]),
                    fmt(r["sinter_Mps"]),
                    fmt(r["granular_Mps"]),
                    fmt(r["ratio"]),
                    fmt(r["ratio_pair"]),
                    fmt(r["sinter_ns"]),
                    fmt(r["granular_ns"]),
                ]
                for r in rows
            ],
        ),
        "",
    ]
    ranks = sorted({r["ranks"] for r in rows})
    sizes = sorted({r["atoms"] for r in rows})
    by = {(r["atoms"], r["ranks"]): r for r in rows}
    hdr = ["discs"] + [
        f"{PAIR_STYLES[k]}, {nr} rank{'s' if nr > 1 else ''} (ns)"
        for k in PAIR_STYLES
        for nr in ranks
    ]
    sp = {(s["atoms"], s["ranks"]): s for s in speedups}
    extra = sorted({s["ranks"] for s in speedups})
    hdr += [
        f"{PAIR_STYLES[k]} speed-up {nr} : {ranks[0]} rank" for k in PAIR_STYLES for nr in extra
    ]
    tab = []
    for n in sizes:
        cells = [str(n)] + [
            fmt(by[(n, nr)][f"{k}_ns"]) if (n, nr) in by else "-"
            for k in PAIR_STYLES
            for nr in ranks
        ]
        cells += [
            fmt(sp[(n, nr)][f"{k}_speedup"]) if (n, nr) in sp else "-"
            for k in PAIR_STYLES
            for nr in extra
        ]
        tab.append(cells)
    L += [
        "Wall time per particle-step as the system grows (lower is better; flat means the "
        "cost is linear in N):",
        "",
        md_table(hdr, tab),
        "",
    ]
    lo, hi = sizes[0], sizes[-1]
    if lo != hi:
        for k, label in PAIR_STYLES.items():
            a, b = by.get((lo, ranks[0])), by.get((hi, ranks[0]))
            if a and b:
                L.append(
                    f"- {label} on {ranks[0]} rank: {fmt(a[f'{k}_ns'])} ns per particle-step "
                    f"at {lo} discs, {fmt(b[f'{k}_ns'])} ns at {hi} "
                    f"({fmt(b[f'{k}_ns'] / a[f'{k}_ns'])}x)."
                )
        L.append("")
    if figure:
        L += [f"![cost per particle-step](performance/{figure})", ""]
    return L
