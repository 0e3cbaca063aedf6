"""Run names for a replay of several runs: what differs between them (``mass 800 kg``)."""

from __future__ import annotations

import re
from typing import Sequence

from chuteviz.case import Case, case_to_dict
from chuteviz.labels import plain_name, unit_of

#: Short names of the keys a sweep usually varies; others are named from the key itself.
SHORT = {
    "payload.mass_kg": "mass",
    "payload.inertia_kg_m2": "payload inertia",
    "canopy.diameter_m": "D0",
    "canopy.trailing_distance_m": "L",
    "canopy.mass_kg": "canopy mass",
    "initial.pitch_deg": "pitch",
    "initial.yaw_deg": "yaw",
    "initial.altitude_m": "release",
    "wind.turbulence.seed": "seed",
    "wind.turbulence.intensity": "turbulence",
    "wind.gusts[0].magnitude_m_s": "gust",
    "wind.gusts[0].direction_deg": "gust from",
    "wind.gusts[0].onset_altitude_m": "gust at",
    "equations": "",
}
MAX_KEYS = 3   # more differences than this: the runs are different cases, named by case name
_SWEEP_NAME = re.compile(r"-\d{5}$")   # the names run_sweep gives its cases


def _flat(data, prefix=""):
    """Dotted keys as sweeps write them: ``wind.gusts[0].magnitude_m_s``."""
    out = {}
    for k, v in data.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flat(v, key + "."))
        elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            for i, item in enumerate(v):
                out.update(_flat(item, f"{key}[{i}]."))
        else:
            out[key] = v
    return out


def _value(key: str, v) -> str:
    name = SHORT.get(key, plain_name(key))
    unit = unit_of(key)
    unit = "°" if unit == "deg" else unit
    if isinstance(v, float):
        text = f"{v:g}"
    elif isinstance(v, list):
        text = "[" + ", ".join(f"{x:g}" if isinstance(x, float) else str(x) for x in v) + "]"
    else:
        text = str(v)
    text = f"{text}{unit}" if unit == "°" else f"{text} {unit}" if unit else text
    return f"{name} {text}" if name else text


def _inert(flat: dict) -> set[str]:
    """Keys that change nothing in this case: a seed of a random model that is off (a
    sweep gives every case its own seeds, used or not)."""
    out = set()
    if not flat.get("resonance.shedding_force_coefficient"):
        out.add("resonance.seed")
    if (flat.get("wind.turbulence.intensity") == "none"
            and not flat.get("wind.turbulence.sigma_m_s")):
        out.add("wind.turbulence.seed")
    return out


def differing_keys(cases: Sequence[Case]) -> list[str]:
    """The case keys (dotted) whose values are not the same in every case, in case order
    (seeds of models that are off in every case left out)."""
    flats = [_flat(case_to_dict(c)) for c in cases]
    inert = set.intersection(*(_inert(f) for f in flats))
    keys = [k for k in flats[0] if k not in ("name", "description") and k not in inert]
    keys = [k for k in keys if any(f.get(k) != flats[0].get(k) for f in flats[1:])]
    # the swept numbers first, then choices (the equation form), then the seeds
    return sorted(keys, key=lambda k: (k.endswith("seed"),
                                       not isinstance(flats[0].get(k), (int, float))))


def run_labels(cases: Sequence[Case]) -> list[str]:
    """One display name per run.

    Runs whose case names the user chose (all different, not a sweep's ``<sweep>-00012``)
    keep them. Otherwise each run is named by the values that differ: ``mass 800 kg,
    as-published, seed 2``; with more than :data:`MAX_KEYS` differences, by case name.
    """
    names = [c.name for c in cases]
    if len(cases) < 2:
        return names
    if len(set(names)) == len(names) and not any(_SWEEP_NAME.search(n) for n in names):
        return names
    keys = differing_keys(cases)
    if not keys or len(keys) > MAX_KEYS:
        return names
    flats = [_flat(case_to_dict(c)) for c in cases]
    return [", ".join(_value(k, f[k]) for k in keys) for f in flats]


def first_value(case: Case, keys: Sequence[str]) -> str:
    """A sweep run's value of the first key that differs (``L 45 m``), or its case name."""
    if not keys:
        return case.name
    return _value(keys[0], _flat(case_to_dict(case)).get(keys[0]))


def span(first: str, last: str) -> str:
    """``mass 500 → 2500 kg`` from two labels of one key (else ``first → last``)."""
    a, b = first.split(" "), last.split(" ")
    if len(a) == len(b) == 3 and a[0] == b[0] and a[2] == b[2]:
        return f"{a[0]} {a[1]} → {b[1]} {a[2]}"
    return f"{first} → {last}"


def sort_key(case: Case, keys: Sequence[str]):
    """Order of runs in a sweep view: by the differing values, numbers before text."""
    flat = _flat(case_to_dict(case))
    return tuple((0, v, "") if isinstance(v, (int, float)) else (1, 0, str(v))
                 for v in (flat.get(k) for k in keys))
