"""Shapes for the 3D system view, in the payload frame (z up along the symmetry axis from the
payload to the canopy; units metres). Pure numpy, no viewer imports."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Mesh:
    vertices: np.ndarray  # (n, 3)
    triangles: np.ndarray  # (m, 3) uint32
    normals: np.ndarray  # (n, 3)


def canopy_dome(projected_diameter_m: float, skirt_height_m: float, *, depth_ratio: float = 0.42,
                vent_ratio: float = 0.07, n_around: int = 48, n_rings: int = 14) -> Mesh:
    """An inflated canopy: a spherical cap of rim diameter d_p with its skirt at z = skirt
    height and its apex above, with a vent hole.

    ``depth_ratio`` is the cap height over d_p (0.42, about a DGB disk's inflated shape;
    representative), ``vent_ratio`` the vent diameter over d_p.
    """
    r = 0.5 * projected_diameter_m
    h = depth_ratio * projected_diameter_m
    big_r = (r * r + h * h) / (2 * h)  # sphere radius through the rim and the apex
    center_z = skirt_height_m + h - big_r
    theta_rim = np.arcsin(min(r / big_r, 1.0))
    theta_vent = np.arcsin(min(0.5 * vent_ratio * projected_diameter_m / big_r, 1.0))
    # polar angle from the apex: vent edge ... rim (beyond 90 deg if the cap is deep)
    if h > big_r:
        theta_rim = np.pi - theta_rim
    polar = np.linspace(theta_vent, theta_rim, n_rings)
    az = np.linspace(0.0, 2 * np.pi, n_around, endpoint=False)
    pp, aa = np.meshgrid(polar, az, indexing="ij")
    nx, ny, nz = np.sin(pp) * np.cos(aa), np.sin(pp) * np.sin(aa), np.cos(pp)
    verts = np.stack([big_r * nx, big_r * ny, center_z + big_r * nz], -1).reshape(-1, 3)
    normals = np.stack([nx, ny, nz], -1).reshape(-1, 3)
    tris = []
    for i in range(n_rings - 1):
        for j in range(n_around):
            a = i * n_around + j
            b = i * n_around + (j + 1) % n_around
            c = (i + 1) * n_around + j
            d = (i + 1) * n_around + (j + 1) % n_around
            tris += [(a, c, b), (b, c, d)]
    return Mesh(verts, np.asarray(tris, dtype=np.uint32), normals)


def rim_points(projected_diameter_m: float, skirt_height_m: float, n: int = 16) -> np.ndarray:
    """Points on the canopy skirt where the suspension lines attach, shape (n, 3)."""
    az = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    r = 0.5 * projected_diameter_m
    return np.stack([r * np.cos(az), r * np.sin(az), np.full(n, skirt_height_m)], -1)


def rigging(trailing_distance_m: float, projected_diameter_m: float, n_lines: int = 16,
            confluence_fraction: float = 0.25):
    """Riser and suspension lines: a riser from the payload (origin) to the confluence point,
    then one line to each rim point. The canopy CP (its centroid) sits at z = L; the skirt is
    placed a little below it so the dome's centroid falls near L.

    Returns
    -------
    strips : list of (2, 3) arrays
    skirt_height_m : float
    """
    skirt = trailing_distance_m - 0.15 * projected_diameter_m
    confluence = np.array([0.0, 0.0, confluence_fraction * skirt])
    strips = [np.array([[0.0, 0.0, 0.0], confluence])]
    strips += [np.array([confluence, p]) for p in rim_points(projected_diameter_m, skirt, n_lines)]
    return strips, skirt


def nice_step(span: float) -> float:
    """A round grid step (1, 2 or 5 times a power of ten) giving 4-10 lines over ``span``."""
    if not np.isfinite(span) or span <= 0:
        return 1.0
    raw = span / 6.0
    p = 10.0 ** np.floor(np.log10(raw))
    for m in (1.0, 2.0, 5.0, 10.0):
        if m * p >= raw:
            return float(m * p)
    return float(10 * p)


def decade_range(lo: float, hi: float) -> tuple[float, float]:
    """A plot's y range for data in [lo, hi], rounded out to the smallest power-of-ten step
    that the data spans at most 10 times.

    Rerun's plots label their grid at powers of ten only, and drop a step's labels when they
    would be crowded: a range of +-8 in a 300 px panel shows a single "0" (16 steps of 1).
    Rounded to +-10 it shows -10, 0 and 10; 0-80 km keeps its eight 10 km steps.
    """
    if not (np.isfinite(lo) and np.isfinite(hi)):
        return -1.0, 1.0
    if hi - lo <= 1e-12 * max(abs(lo), abs(hi), 1.0):   # constant: a decade around it
        s = 10.0 ** np.floor(np.log10(abs(lo))) if lo != 0 else 1.0
        return float(lo - s), float(hi + s)
    s = 10.0 ** np.ceil(np.log10((hi - lo) / 10.0) - 1e-9)
    lo, hi = s * np.floor(lo / s + 1e-9), s * np.ceil(hi / s - 1e-9)
    pad = 0.04 * (hi - lo)   # a label exactly on the edge is not drawn
    return float(lo - pad), float(hi + pad)


def grid_2d(x_lim: tuple[float, float], y_lim: tuple[float, float]):
    """Grid lines and their labels for a 2D phase plot (y up: returned with y negated, as the
    2D view draws +y downwards).

    Returns
    -------
    strips : list of (2, 2) arrays; label_positions : (k, 2); labels : list of str
    """
    span = max(x_lim[1] - x_lim[0], y_lim[1] - y_lim[0])
    step = nice_step(span)
    lo = np.floor(min(x_lim[0], y_lim[0]) / step) * step
    hi = np.ceil(max(x_lim[1], y_lim[1]) / step) * step
    ticks = np.arange(lo, hi + 0.5 * step, step)
    strips, pos, labels = [], [], []
    for v in ticks:
        strips.append(np.array([[v, -lo], [v, -hi]]))
        strips.append(np.array([[lo, -v], [hi, -v]]))
        pos += [[v, -lo], [lo, -v]]
        labels += [f"{v:g}", f"{v:g}"]
    return strips, np.asarray(pos), labels
