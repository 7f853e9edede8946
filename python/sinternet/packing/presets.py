"""Presets, the options of ``sinternet pack`` and the printed summary."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from ..errors import UserError
from .base import (
    BENCHMARK_CIRCLE_DIAMETER,
    BENCHMARK_N,
    BENCHMARK_RADIUS,
    PAPER_CIRCLE_DIAMETER,
    PAPER_N,
    PAPER_RADIUS,
    Packing,
)
from .generators import random_packing, regular_packing

# ---------------------------------------------------------------------------------------------
# Presets and the command-line entry point
# ---------------------------------------------------------------------------------------------
PRESETS: dict[str, dict[str, Any]] = {
    # the paper's layer (section 2, Fig. 3a): area fraction 0.80
    "paper500": {
        "method": "random",
        "n": PAPER_N,
        "radius": PAPER_RADIUS,
        "circle_diameter": PAPER_CIRCLE_DIAMETER,
    },
    # the random benchmark of Fig. 1a: area fraction 0.78
    "random50": {
        "method": "random",
        "n": BENCHMARK_N,
        "radius": BENCHMARK_RADIUS,
        "circle_diameter": BENCHMARK_CIRCLE_DIAMETER,
    },
    # the regular benchmark of Fig. 1e
    "regular50": {
        "method": "regular",
        "n": BENCHMARK_N,
        "radius": BENCHMARK_RADIUS,
        "circle_diameter": BENCHMARK_CIRCLE_DIAMETER,
    },
}
DEFAULT_PRESET = "paper500"


def make_preset(
    name: str = DEFAULT_PRESET, seed: int = 0, h0_spread: float | None = None, **overrides: Any
) -> Packing:
    """Build a preset packing, optionally overriding its parameters.

    Parameters
    ----------
    name : str
        A key of :data:`PRESETS`.
    seed : int
        Seed (ignored by the regular lattice).
    h0_spread : float, optional
        Spread of the initial necks (see :func:`random_packing`); random presets only.
    **overrides
        Keyword arguments of :func:`random_packing` / :func:`regular_packing`; giving
        ``area_fraction`` replaces the preset's circle diameter.

    Raises
    ------
    UserError
        Unknown preset or parameter, or an impossible packing.
    """
    if name not in PRESETS:
        raise UserError(f"unknown packing preset {name!r}; choose one of {', '.join(PRESETS)}")
    kwargs = {k: v for k, v in PRESETS[name].items() if k != "method"}
    if overrides.get("area_fraction") is not None and overrides.get("circle_diameter") is None:
        kwargs.pop("circle_diameter")
    kwargs.update(overrides)
    if PRESETS[name]["method"] == "regular":
        p = kwargs.pop("polydispersity", 0.0) or 0.0
        if p != 0:
            raise UserError("the regular (triangular-lattice) packing has equal discs only")
        if h0_spread is not None:
            raise UserError(
                "the regular (triangular-lattice) packing has equal necks only; "
                "h0 spread applies to the random presets"
            )
        allowed = {"n", "radius", "circle_diameter", "h0_over_R", "area_fraction"}
        func: Callable[..., Packing] = regular_packing
    else:
        kwargs["seed"] = seed
        kwargs["h0_spread"] = h0_spread
        allowed = {
            "n",
            "radius",
            "circle_diameter",
            "area_fraction",
            "seed",
            "h0_over_R",
            "polydispersity",
            "distribution",
            "capture_gap_over_R",
            "max_steps",
            "h0_spread",
        }
        func = random_packing
    unknown = sorted(set(kwargs) - allowed)
    if unknown:
        raise UserError(f"unknown option for the {name} packing: {', '.join(unknown)}")
    return func(**kwargs)


#: Command-line option name -> generator keyword.
_OPTION_NAMES = {
    "n": "n",
    "radius": "radius",
    "diameter": "circle_diameter",
    "circle_diameter": "circle_diameter",
    "area_fraction": "area_fraction",
    "h0": "h0_over_R",
    "h0_over_R": "h0_over_R",
    "polydispersity": "polydispersity",
    "distribution": "distribution",
    "h0_spread": "h0_spread",
}


def pack_from_options(preset: str | None = None, **options: Any) -> Packing:
    """The packing of ``sinternet pack``: a preset with command-line overrides.

    Parameters
    ----------
    preset : str or None
        Preset name; None means ``paper500``.
    **options
        ``n``, ``radius``, ``diameter``, ``area_fraction``, ``seed``, ``h0`` (h0/R),
        ``polydispersity``, ``distribution``, ``h0_spread``; None means "not given" (the
        preset's value).

    Raises
    ------
    UserError
        Unknown option, both ``diameter`` and ``area_fraction``, or an impossible packing.
    """
    seed = options.pop("seed", None)
    spread = options.pop("h0_spread", None)
    overrides: dict[str, Any] = {}
    for key, value in options.items():
        if value is None:
            continue
        if key not in _OPTION_NAMES:
            raise UserError(f"unknown packing option {key!r}")
        overrides[_OPTION_NAMES[key]] = value
    return make_preset(
        preset or DEFAULT_PRESET, seed=0 if seed is None else seed, h0_spread=spread, **overrides
    )


def summary_lines(packing: Packing) -> list[str]:
    """The figures ``sinternet pack`` prints, one per line."""
    s = packing.stats()
    r = s["radii"]
    ov = s["overlap_over_Rp"]
    seed = "" if packing.seed is None else f", seed {packing.seed}"
    poly = packing.params.get("polydispersity", 0.0)
    lines = [
        f"method {packing.method}{seed}: {s['N']} discs, mean radius {r['mean'] * 1e6:.4g} um"
        + (
            f" (relative std {r['relative_std']:.3f}, {packing.params.get('distribution')})"
            if poly
            else ""
        ),
        f"circle diameter {packing.circle_diameter * 1e3:.5g} mm, area fraction "
        f"{s['area_fraction']:.4f}, layer radius {s['layer_radius'] / packing.circle_radius:.3f}"
        f" of the circle",
        f"contacts {s['contacts']}, mean coordination {s['mean_coordination']:.3f}, largest "
        f"cluster {100 * s['largest_cluster_fraction']:.1f} % of the discs",
    ]
    if ov["min"] is not None:
        spread = packing.params.get("h0_spread")
        lines.append(
            f"overlap h/R_p: min {ov['min']:.4g}, max {ov['max']:.4g} (h0/R = "
            f"{packing.h0_over_R:g}, neck a0/R_p = {math.sqrt(2 * packing.h0_over_R):.4f}"
            + (
                f", h0 spread {spread:g}: necks drawn log-uniform in "
                f"{packing.h0_over_R / math.sqrt(spread):.3g}.."
                f"{packing.h0_over_R * math.sqrt(spread):.3g}"
                if spread
                else ""
            )
            + ")"
        )
    else:
        lines.append("no contacts")
    o = s["order"]
    fabric = s["fabric_anisotropy"]
    lines.append(
        f"order: crystalline {100 * o['crystalline_fraction']:.1f} % (>= 5 neighbours within "
        f"{o['shell']:g} (R_i + R_j), |psi6| > 0.9), 6 neighbours "
        f"{100 * o['six_neighbour_fraction']:.1f} %, mean |psi6| {o['mean_abs_psi6']:.3f}, "
        f"fabric anisotropy " + ("n/a" if fabric is None else f"{fabric:.3f}")
    )
    lines.append(
        f"6-coordinated {100 * s['six_coordinated_fraction']:.1f} %, rattlers "
        f"{100 * s['rattler_fraction']:.1f} %, isolated pairs {s['isolated_pairs']}, "
        f"contact triangles {s['triangles']}"
    )
    if "seconds" in packing.params:
        lines.append(f"packed in {packing.params['seconds']:.2f} s")
    return lines
