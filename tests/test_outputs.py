"""One overwrite rule for every output (issue 13, part 4; chuteviz/outputs.py).

For each command, a file a user already has where the command would write (explicitly or
implicitly) is refused in one line naming --force, and left untouched; a dangling symlink
given as the output is refused and its target never created.
"""

import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SENTINEL = b"a user's file\n"

pytestmark = pytest.mark.cli


def cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "chuteviz", *map(str, args)],
                          capture_output=True, text=True, cwd=cwd or REPO, timeout=300)


@pytest.fixture(scope="module")
def log(tmp_path_factory):
    d = tmp_path_factory.mktemp("log")
    r = cli("simulate", "baseline", "--set", "initial.altitude_m=1500", "--set",
            "initial.velocity_m_s=[0,0,7]", "-o", d / "run.mcap")
    assert r.returncode == 0, r.stderr
    return d / "run.mcap"


def _refused(r, path):
    err = r.stderr.strip().splitlines()
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert len(err) == 1 and "pass --force" in err[0] and "Traceback" not in r.stderr, err
    assert path.read_bytes() == SENTINEL


def _cases(log, d):
    """(argv, the path that already holds the user's file) per command."""
    return [
        (["simulate", "baseline", "-o", d / "a.mcap"], d / "a.mcap"),
        (["export", log, "-o", d / "b.csv"], d / "b.csv"),
        (["view", log, "-o", d / "c.rrd"], d / "c.rrd"),
        (["view", log, "--screenshot", d / "e.png"], d / "e.png"),
        (["view", log, "--screenshot", d / "f.png"], d / "f.rrd"),    # implicit recording
        (["view", log], log.with_suffix(".rrd")),                      # implicit, no display
        (["resonance", log, "-o", d / "res"], d / "res" / "frequencies.png"),
        (["stability", "baseline", "-o", d / "stab"], d / "stab" / "modes.csv"),
        (["stability", "baseline", "--map", "payload.mass_kg=1000:1600:3",
          "canopy.trailing_distance_m=40:80:3", "-o", d / "map"], d / "map" / "report.md"),
        (["sweep", d / "s.toml", "-o", d / "sw"], d / "sw" / "results.csv"),
        (["demo", "--no-viewer", "--recordings", d / "rec"], d / "rec" / "coning-20.rrd"),
    ]


@pytest.mark.parametrize("k", range(11))
def test_every_command_refuses_to_replace_a_users_file(log, tmp_path, k):
    (tmp_path / "s.toml").write_text('base = "baseline"\n[set]\n"initial.altitude_m" = 1500.0\n'
                                     '"initial.velocity_m_s" = [0.0, 0.0, 7.0]\n[grid]\n'
                                     '"payload.mass_kg" = [1000.0, 1300.0]\n')
    argv, path = _cases(log, tmp_path)[k]
    path.parent.mkdir(parents=True, exist_ok=True)
    keep = path.read_bytes() if path.exists() else None
    path.write_bytes(SENTINEL)
    try:
        _refused(cli(*argv), path)
    finally:
        if keep is not None:
            path.write_bytes(keep)
        elif path == log.with_suffix(".rrd"):
            path.unlink()


def test_a_dangling_symlink_is_not_followed(log, tmp_path):
    target = tmp_path / "elsewhere" / "target.csv"
    link = tmp_path / "out.csv"
    link.symlink_to(target)
    r = cli("export", log, "-o", link)
    assert r.returncode == 2 and "symbolic link" in r.stderr and "pass --force" in r.stderr
    assert not target.exists()
    r = cli("export", log, "-o", link, "--force")   # with --force the link is replaced
    assert r.returncode == 0, r.stderr
    assert not link.is_symlink() and link.is_file() and not target.exists()


def test_force_replaces(log, tmp_path):
    out = tmp_path / "b.csv"
    out.write_bytes(SENTINEL)
    r = cli("export", log, "-o", out, "--force")
    assert r.returncode == 0 and out.read_bytes() != SENTINEL
