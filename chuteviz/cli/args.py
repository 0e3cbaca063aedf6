"""Parsing of the CLI's own argument syntax (``KEY=START:STOP:N``, ``TOP:BOTTOM`` in km)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from chuteviz.errors import ChutevizError

if TYPE_CHECKING:  # pragma: no cover
    from chuteviz.analysis.stability import MapAxis


#: The most values an axis or an altitude grid may have (a 1001 x 1001 map is a day's work).
MAX_POINTS = 10_000


def map_axis(text: str) -> "MapAxis":
    """``--map KEY=START:STOP:N`` (N values, ends included) or ``KEY=v1,v2,...``."""
    from chuteviz.analysis.stability import MapAxis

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
            if n > MAX_POINTS:
                raise ChutevizError(f"--map {key}: {n} values is more than {MAX_POINTS}")
            values = np.linspace(float(a), float(b), n)
        else:
            values = np.array([float(v) for v in spec.split(",") if v.strip()])
        if not np.all(np.isfinite(values)):
            raise ValueError
    except ValueError:
        raise ChutevizError(f"--map {key}: {spec!r} is not START:STOP:N with numbers and "
                            "N >= 2 (or a comma-separated list of numbers)") from None
    if values.size == 0:
        raise ChutevizError(f"--map {key}: the range is empty")
    try:
        return MapAxis(key, values)
    except ChutevizError as e:
        raise ChutevizError(f"--map {e}: {spec!r}") from None


def finite(text: str, flag: str, low: float | None = None, positive: bool = False) -> float:
    """A finite number for a flag (``--at``, ``--strouhal``), at least ``low``."""
    try:
        v = float(text)
    except ValueError:
        raise ChutevizError(f"{flag}: {text!r} is not a number") from None
    if not np.isfinite(v) or (positive and not v > 0) or (low is not None and v < low):
        need = "> 0 and finite" if positive else f">= {low:g} and finite" if low is not None \
            else "finite"
        raise ChutevizError(f"{flag}: must be {need} (got {text})")
    return v


def viewer_url(text: str, flag: str = "--connect") -> str:
    """A viewer's gRPC URL, checked for form (``rerun+http://HOST:PORT/proxy``) and for a
    listener at HOST:PORT, so that a wrong one is an error rather than a wait for ever."""
    import socket
    from urllib.parse import urlsplit

    parts = urlsplit(text)
    try:
        port = parts.port
    except ValueError:
        port = None
    if parts.scheme not in ("rerun", "rerun+http", "rerun+https") or not parts.hostname \
            or port is None:
        raise ChutevizError(f"{flag} {text!r}: expected rerun+http://HOST:PORT/proxy, e.g. "
                            "rerun+http://127.0.0.1:9876/proxy")
    try:
        with socket.create_connection((parts.hostname, port), timeout=3):
            pass
    except OSError as e:
        raise ChutevizError(f"{flag} {text}: no viewer answers at {parts.hostname}:{port} "
                            f"({e.strerror or e}); start one with: rerun") from None
    return text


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
    if parts[2] > MAX_POINTS:
        raise ChutevizError(f"{flag}: {int(parts[2])} altitudes is more than {MAX_POINTS}")
    return np.linspace(parts[0] * 1e3, parts[1] * 1e3, int(parts[2]))


def _numbers(text: str, flag: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(":")]
    except ValueError:
        raise ChutevizError(f"{flag}: {text!r} must be numbers separated by ':'") from None
    if not all(np.isfinite(values)):
        raise ChutevizError(f"{flag}: {text!r} must be finite numbers")
    return values
