"""Which pump-file keys a calibration may fit, and the bounds each one moves in."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

from ..edges import suggest
from ..pump import schema
from ..pump.errors import PumpFileError
from ..pump.model import Pump, get_si

__all__ = [
    "DEFAULT_FACTOR",
    "GEOMETRY_PREFIXES",
    "bounds_for",
    "check_fit_keys",
    "fittable_keys",
    "is_geometry_key",
    "parse_bounds",
]

# Keys that the geometry builder reads (build_geometry, mesh_setup, bores, tables); the
# grooves and the whole housing are included to be safe: a rebuild is slow but never wrong.
GEOMETRY_PREFIXES = (
    "gears.",
    "tool.",
    "housing.",
    "grooves.",
    "chambers.",
    "lateral_gap.drain_inner_radius_mm",
    "lateral_gap.drain_width_factor",
    "leakage.tip.closed_below_um",
)

DEFAULT_FACTOR = 5.0
"""Default bounds: [initial / 5, initial * 5] for a positive parameter (then the schema range)."""


def fittable_keys() -> tuple[str, ...]:
    """Pump-file keys a calibration may fit: differentiable numbers, not numerics settings."""
    return tuple(k for k in schema.numeric_keys() if not k.startswith("numerics."))


def is_geometry_key(key: str) -> bool:
    """Whether fitting ``key`` needs the geometry tables rebuilt at every evaluation."""
    return key.startswith(GEOMETRY_PREFIXES)


def check_fit_keys(keys: Sequence[str]) -> tuple[str, ...]:
    """The keys, checked: raises :class:`PumpFileError` naming a bad key and close matches."""
    keys = tuple(k.strip() for k in keys)
    allowed = fittable_keys()
    problems = []
    if not keys or any(not k for k in keys):
        raise PumpFileError(
            "--fit: give one or more pump-file keys separated by commas, e.g. "
            "lateral_gap.height_mm,leakage.flank.cq_max",
            key="fit",
            value=",".join(keys),
            allowed="a differentiable number key of the pump file",
        )
    for k in keys:
        if k in allowed:
            continue
        close = suggest(k, allowed, n=4, cutoff=0.5)
        hint = f"; close matches: {', '.join(close)}" if close else ""
        if k in schema.FIELDS_BY_KEY:
            why = "is not a differentiable number (a choice, integer, text or numerics setting)"
        else:
            why = "is not a key of the pump file"
        problems.append(
            PumpFileError(
                f"{k!r} {why}; allowed: a differentiable number key of the pump file{hint}",
                key=k,
                value=k,
                allowed="a differentiable number key (see gpjax_pump/pump/schema.py)",
            )
        )
    seen = set()
    for k in keys:
        if k in seen:
            problems.append(PumpFileError(f"{k!r} is listed twice", key=k, value=k))
        seen.add(k)
    if problems:
        raise PumpFileError.collect(problems, source="--fit")
    return keys


def parse_bounds(items: Sequence[str]) -> dict[str, tuple[float, float]]:
    """``["key=lo:hi", ...]`` (file units) -> ``{key: (lo, hi)}``; raises PumpFileError."""
    out = {}
    for text in items:
        key, sep, rng = text.partition("=")
        key = key.strip()
        lo_s, sep2, hi_s = rng.partition(":")
        try:
            if not (sep and sep2):
                raise ValueError
            lo, hi = float(lo_s), float(hi_s)
        except ValueError:
            raise PumpFileError(
                f"--bounds {text!r}: allowed: key=lo:hi in the key's file unit, e.g. "
                "lateral_gap.height_mm=0.002:0.05",
                key=key or None,
                value=text,
                allowed="key=lo:hi",
            ) from None
        out[key] = (lo, hi)
    return out


def bounds_for(
    pump: Pump, keys: Sequence[str], bounds: Mapping[str, tuple[float, float]] | None
) -> list[tuple[float, float, float]]:
    """Per key: (initial, lo, hi) in file units, checked; raises PumpFileError.

    Cheap (no model): the command line calls it to refuse bad bounds before the geometry is
    built. Keys without bounds get [initial / 5, initial * 5] (:data:`DEFAULT_FACTOR`) clipped
    to the key's schema range; bounds that are given must lie inside that range.
    """
    bounds = dict(bounds or {})
    problems = []
    for k in bounds:
        if k not in keys:
            problems.append(
                PumpFileError(
                    f"{k!r} is not among the fitted keys ({', '.join(keys)})",
                    key=k,
                    value=k,
                    allowed="one of the --fit keys",
                )
            )
    out = []
    for k in keys:
        spec = schema.field(k)
        x0 = float(get_si(pump, k)) / spec.scale
        if k in bounds:
            lo, hi = bounds[k]
        elif x0 > 0:
            lo, hi = x0 / DEFAULT_FACTOR, x0 * DEFAULT_FACTOR
        elif x0 < 0:
            lo, hi = x0 * DEFAULT_FACTOR, x0 / DEFAULT_FACTOR
        else:
            problems.append(
                PumpFileError(
                    f"{k} starts at 0, so no default range can be scaled from it; "
                    f"give --bounds {k}=lo:hi",
                    key=k,
                    value=x0,
                    allowed="explicit bounds",
                )
            )
            continue
        if k not in bounds:
            # Default bounds are clipped to the schema range; a user's must lie inside it.
            if spec.low is not None:
                lo = max(lo, spec.low)
            if spec.high is not None:
                hi = min(hi, spec.high)
        ok = math.isfinite(lo) and math.isfinite(hi) and lo < hi
        inside = spec.in_range(lo) and spec.in_range(hi)
        if spec.low_open and lo == spec.low:
            # The transform never reaches the bound itself, so an open bound may be touched.
            inside = spec.in_range(hi)
        if not ok or not inside:
            problems.append(
                PumpFileError(
                    f"{k}={lo:g}:{hi:g}: need lo < hi, both {spec.allowed()}",
                    key=k,
                    value=(lo, hi),
                    allowed=spec.allowed(),
                )
            )
            continue
        if not lo < x0 < hi:
            problems.append(
                PumpFileError(
                    f"{k}={lo:g}:{hi:g}: the initial value {x0:g} lies outside; "
                    "widen the bounds or start inside them with --set",
                    key=k,
                    value=x0,
                    allowed=f"bounds with lo < {x0:g} < hi",
                )
            )
            continue
        out.append((x0, lo, hi))
    if problems:
        raise PumpFileError.collect(problems, source="--bounds")
    return out
