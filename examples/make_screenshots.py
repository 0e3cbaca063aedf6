"""Regenerate the viewer screenshots in docs/images/.

    python examples/make_screenshots.py [-o DIR] [--only NAME ...]

Each picture is a replay rendered headlessly at the moment chuteviz picks for it (the
largest swing, or the completed cone), after the recording has fully loaded, so the same
code gives the same pictures:

* ``pitch-10.png``: planar pitching (one run), and ``pitch-10-flight_state.png``, its second tab;
* ``coning-trim15.png``: steady coning, the ring seen from above;
* ``equation-forms.png``: pitch-10 under the consistent and the printed Q equation, compared;
* ``payload-mass-sweep.png``: five payload masses from a 10 deg pitch offset, as a sweep view.

Needs a Vulkan driver; on a machine without a GPU: apt-get install -y mesa-vulkan-drivers.
"""

import argparse
import tempfile
from pathlib import Path

import chuteviz
from chuteviz import viewer
from chuteviz.viewer import app

OUT = Path(__file__).resolve().parents[1] / "docs" / "images"
WIDTH_PX = 1440   # keep the repository light


def _cases():
    mass = [chuteviz.load_case("pitch-10", {"payload.mass_kg": m, "name": f"mass-{k:05d}"})
            for k, m in enumerate((500.0, 1000.0, 1500.0, 2000.0, 2500.0))]
    return {
        "pitch-10": ([chuteviz.load_case("pitch-10")], True),
        "coning-trim15": ([chuteviz.load_case("coning-trim15")], False),
        "equation-forms": ([chuteviz.load_case("pitch-10"),
                            chuteviz.load_case("pitch-10", equations="as-published")], False),
        "payload-mass-sweep": (mass, False),
    }


def _shrink(png: Path) -> None:
    try:
        from PIL import Image
    except ImportError:
        return
    im = Image.open(png)
    im.resize((WIDTH_PX, round(WIDTH_PX * im.height / im.width)), Image.LANCZOS).save(
        png, optimize=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-o", "--output", type=Path, default=OUT)
    ap.add_argument("--only", nargs="+", metavar="NAME", help="just these pictures")
    args = ap.parse_args()
    unknown = sorted(set(args.only or ()) - set(_cases()))
    if unknown:
        ap.error(f"--only: no picture named {', '.join(unknown)}; choose from "
                 f"{', '.join(_cases())}")
    args.output.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp())
    for name, (cases, all_tabs) in _cases().items():
        if args.only and name not in args.only:
            continue
        sc = app.scene([chuteviz.simulate(case) for case in cases])
        rrd = app.write_rrd(sc, work / f"{name}.rrd")
        shot = viewer.render(rrd, args.output / f"{name}.png", at_time_s=app.interesting_time(sc),
                             all_tabs=all_tabs)
        for png in [shot.png, *shot.tabs.values()]:
            _shrink(png)
            print(f"wrote {png}")


if __name__ == "__main__":
    main()
