"""Parsing of the CLI's own argument syntax (``KEY=START:STOP:N``, ``TOP:BOTTOM`` in km)."""

from __future__ import annotations

import numpy as np

from chuteviz.analysis.stability import MapAxis
from chuteviz.errors import ChutevizError


def map_axis(text: str) -> MapAxis:
    """``--map KEY=START:STOP:N`` (N values, ends included) or ``KEY=v1,v2,...``."""
    if "=" not in text:
        raise ChutevizError(f"--map {text!r}: expected KEY=START:STOP:N, e.g. "
                            "payload.mass_kg=400:3000:41")
    key, spec = text.split("=", 1)
    key = key.strip()
    try:
        if ":" in spec:
            a, b, n = spec.split(":")
            n = int(n)
            if n < 1:
                raise ValueError
            values = np.linspace(float(a), float(b), n)
        else:
            values = np.array([float(v) for v in spec.split(",") if v.strip()])
    except ValueError:
        raise ChutevizError(f"--map {key}: {spec!r} is not START:STOP:N with numbers and "
                            "N >= 1 (or a comma-separated list of numbers)") from None
    if values.size == 0:
        raise ChutevizError(f"--map {key}: the range is empty")
    return MapAxis(key, values)


def km_band(text: str, flag: str) -> tuple[float, float]:
    """``TOP:BOTTOM`` in km as (top, bottom) [m]."""
    parts = _numbers(text, flag)
    if len(parts) != 2:
        raise ChutevizError(f"{flag}: expected TOP:BOTTOM in km, e.g. 10:0")
    if not parts[0] > parts[1]:
        raise ChutevizError(f"{flag}: needs TOP > BOTTOM (got {text})")
    return parts[0] * 1e3, parts[1] * 1e3


def km_grid(text: str, flag: str) -> np.ndarray:
    """``START:STOP:N`` in km as N altitudes [m]."""
    parts = _numbers(text, flag)
    if len(parts) != 3 or parts[2] < 2 or parts[2] != int(parts[2]):
        raise ChutevizError(f"{flag}: expected START:STOP:N in km with N >= 2, e.g. 0:80:161")
    return np.linspace(parts[0] * 1e3, parts[1] * 1e3, int(parts[2]))


def _numbers(text: str, flag: str) -> list[float]:
    try:
        return [float(v) for v in text.split(":")]
    except ValueError:
        raise ChutevizError(f"{flag}: {text!r} must be numbers separated by ':'") from None
