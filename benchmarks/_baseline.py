"""The tree issue 15 measured its "now" figures on, for a same-run baseline.

Issue 15 gives three of its targets as absolute times: ``chuteviz simulate pitch-10``
<= 0.35 s (it took 0.97 s), the 1000-case Monte Carlo <= 8 s (21-36 s) and the 41 x 41
stability map <= 1 s (4.4-6.1 s). Its own rule is that every target is a ratio measured
in the same run as its reference, and this VM's speed varies by 2-3x from day to day
(``python -c pass`` has taken 0.05 s and 0.10 s, the numba floor 0.7 s and 2.0 s). So the
benchmarks also run the code the issue measured, commit ISSUE15_COMMIT (extracted with
``git archive``; its numba caches are compiled on the first run), in the same rounds, and
turn each absolute target into the speed-up it asks for: the issue's "now" over the target.
Where the issue gives a range, the verdict takes its slowest figure, the strictest reading
(36 / 8 = 4.5x for the Monte Carlo, 6.1 / 1 = 6.1x for the map), and also says whether the
fastest figure's reading (21 / 8 = 2.63x, 4.4 / 1 = 4.4x) is met.
"""

from __future__ import annotations

import os
import statistics
import subprocess
import tarfile
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

#: The last commit before issue 15's changes (it added only bench_climit.py to the tree the
#: issue's figures were measured on).
ISSUE15_COMMIT = "29db8165ceac271fc676fa79701064899e0418c9"

#: Speed-ups the absolute targets ask for, (from the issue's fastest "now", from its
#: slowest): its "now" over its target.
REQUIRED_SPEEDUP = {
    "simulate": (0.97 / 0.35, 0.97 / 0.35),
    "monte-carlo": (21.0 / 8.0, 36.0 / 8.0),
    "stability-map": (4.4 / 1.0, 6.1 / 1.0),
}


def cache_dir() -> Path:
    root = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(root) / "chuteviz-bench" / f"tree-{ISSUE15_COMMIT[:12]}"


def baseline_tree() -> tuple[Path | None, str]:
    """(the issue-15 tree's directory, "") or (None, why it is not available).

    Extracted once into ``~/.cache/chuteviz-bench`` (``$XDG_CACHE_HOME``) and kept there,
    so that its numba caches survive between benchmark runs. Needs git and a clone with the
    commit (a shallow clone has not got it)."""
    tree = cache_dir()
    if (tree / "chuteviz" / "__init__.py").exists():
        return tree, ""
    try:
        with tempfile.TemporaryDirectory() as d:
            tar = Path(d) / "tree.tar"
            subprocess.run(["git", "-C", str(REPO), "archive", "-o", str(tar), ISSUE15_COMMIT,
                            "chuteviz", "examples"], check=True, capture_output=True)
            part = tree.with_name(tree.name + ".part")
            with tarfile.open(tar) as t:
                t.extractall(part, **({"filter": "data"} if hasattr(tarfile, "data_filter")
                                      else {}))
            tree.parent.mkdir(parents=True, exist_ok=True)
            part.rename(tree)
    except (OSError, subprocess.CalledProcessError) as e:
        why = (e.stderr.decode(errors="replace").strip().splitlines() or [""])[-1] if \
            isinstance(e, subprocess.CalledProcessError) else str(e)
        return None, (f"the issue-15 tree (commit {ISSUE15_COMMIT[:7]}) is not available "
                      f"({why or e}): it needs git and a full clone")
    return tree, ""


def env_for(tree: Path) -> dict[str, str]:
    """The environment that makes ``python`` import chuteviz from ``tree`` (run it with a cwd
    outside the repository: ``python -m`` puts the cwd first on the path). numpy's huge-page
    advice is off, as the ``chuteviz`` command of this tree runs it (README.md, "Huge
    pages"): the older tree is not charged for the stalls that fix avoids."""
    env = dict(os.environ)
    env.setdefault("NUMPY_MADVISE_HUGEPAGE", "0")
    env["PYTHONPATH"] = os.pathsep.join([str(tree), *filter(None, [env.get("PYTHONPATH")])])
    return env


def rounds(text: str) -> int:
    """An argparse type for ``--repeat``: a whole number of paired rounds, at least 1."""
    import argparse

    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1:
        raise argparse.ArgumentTypeError(f"give a whole number of rounds, at least 1 "
                                         f"(got {text!r})")
    return n


def paired(run, old_env: dict[str, str], repeat: int) -> tuple[list, list]:
    """``run(env)`` of the issue's tree (``old_env``) and of this one (``None``): once each
    to compile or load their caches, then ``repeat`` rounds in turn. Returns (the old
    tree's results, this tree's), round by round."""
    run(old_env)
    run(None)
    old, new = [], []
    for _ in range(repeat):
        old.append(run(old_env))
        new.append(run(None))
    return old, new


def speedup(old: list[float], new: list[float]) -> float:
    """The median of the paired rounds' old / new time ratios."""
    return statistics.median(a / b for a, b in zip(old, new))


def verdict(what: str, speedup: float) -> tuple[bool, str]:
    """(met under the strictest reading, the line to print)."""
    loose, strict = REQUIRED_SPEEDUP[what]
    ok = speedup >= strict
    text = f"{speedup:.2f}x, target >= {strict:.2f}x: {'PASS' if ok else 'FAIL'}"
    if loose < strict:
        text += (f" (the issue's range of 'now' figures asks {loose:.2f}-{strict:.2f}x: "
                 f"{'met' if ok else 'met from its fastest' if speedup >= loose else 'not met'})")
    return ok, text
