"""The command line, run the way a user runs it."""

from __future__ import annotations

import subprocess
import sys

import pytest
from conftest import REPO

pytestmark = pytest.mark.cli


def run(*args, cwd=REPO):
    return subprocess.run([sys.executable, "-m", "chuteviz", *args], capture_output=True,
                          text=True, cwd=cwd, timeout=300)


def test_cases_lists_every_preset_on_one_line():
    r = run("cases")
    assert r.returncode == 0
    lines = r.stdout.strip().splitlines()
    names = [line.split()[0] for line in lines]
    for name in ("baseline", "pitch-10", "pitch-70", "coning-1", "coning-20", "gust-1-single",
                 "gust-25-single", "gust-1-cross", "gust-25-cross"):
        assert name in names


def test_simulate_prints_the_summary():
    r = run("simulate", "pitch-10")
    assert r.returncode == 0, r.stderr
    out = r.stdout
    for words in ("descent time", "impact speed", "max total AoA", "80-40 km", "40-10 km",
                  "10-0  km", "rates < 0.1 deg/s", "from 56."):
        assert words in out


def test_simulate_with_overrides_and_a_user_file():
    r = run("simulate", "baseline", "--set", "payload.mass_kg=800", "--set", "initial.pitch_deg=5")
    assert r.returncode == 0, r.stderr
    r = run("simulate", "examples/my-system.toml", "--equations", "as-published")
    assert r.returncode == 0, r.stderr
    assert "as-published equations" in r.stdout


@pytest.mark.parametrize("args,words", [
    (["simulate", "baseline", "--set", "payload.mass_kg=-5"], "payload.mass_kg: must be > 0"),
    (["simulate", "baseline", "--set", "canopy.diameter_m=0"], "canopy.diameter_m"),
    (["simulate", "baseline", "--set", "canopy.trailing_distance_m=0"], "trailing_distance_m"),
    (["simulate", "baseline", "--set", "payload.mas_kg=1"], "payload.mas_kg: unknown key"),
    (["simulate", "baseline", "--set", "payload.mass_kg=heavy"], "must be a number"),
    (["simulate", "baseline", "--set", "initial.altitude_m=95000"], "initial.altitude_m"),
    (["simulate", "baseline", "--set", "nonsense"], "KEY=VALUE"),
    (["simulate", "no-such-case"], "neither a preset"),
])
def test_bad_input_gives_one_line_and_exit_2(args, words):
    r = run(*args)
    assert r.returncode == 2
    assert "Traceback" not in r.stderr
    err = r.stderr.strip().splitlines()
    assert len(err) == 1 and words in err[0] and err[0].startswith("chuteviz: error:")


def test_malformed_case_file(tmp_path):
    bad = tmp_path / "broken.toml"
    bad.write_text("[payload]\nmass_kg = \n")
    r = run("simulate", str(bad))
    assert r.returncode == 2 and "not valid TOML" in r.stderr and "Traceback" not in r.stderr


def test_example_script_runs():
    r = subprocess.run([sys.executable, "examples/compare_equation_forms.py"], cwd=REPO,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.strip().splitlines()
    assert lines[0].strip().startswith("consistent") and lines[1].strip().startswith("as-published")


def test_summary_is_the_text_the_cli_prints():
    """`print(traj.summary())` in Python shows what `chuteviz simulate` prints (apart from the
    solver's wall time)."""
    import re

    import chuteviz

    r = run("simulate", "pitch-10")
    text = str(chuteviz.simulate(chuteviz.load_case("pitch-10")).summary())
    wall = re.compile(r"\d+\.\d+ s$", re.M)
    assert wall.sub("", r.stdout.strip()) == wall.sub("", text.strip())


def test_a_slow_first_run_says_it_is_compiling(capsys):
    """The notice comes only when the block outlasts its delay (a warm cache is silent)."""
    import time

    from chuteviz.cli.format import notice_if_slow

    with notice_if_slow("compiling ...", after_s=0.05):
        time.sleep(0.3)
    with notice_if_slow("never shown", after_s=5.0):
        pass
    err = capsys.readouterr().err
    assert err == "compiling ...\n"


@pytest.mark.parametrize("argv", [
    ["resonance", "msl-mars"],
    ["stability", "baseline", "--map", "payload.mass_kg=400:3000:3", "canopy.diameter_m=20:40:3"],
])
def test_reports_say_when_they_wrote_no_figures(tmp_path, argv):
    """Without matplotlib (the [plots] extra) the report, tables and recording are written,
    with no traceback, and the command says that no figures were."""
    out = str(tmp_path / "out")
    code = ("import sys; sys.modules['matplotlib'] = None; from chuteviz.cli import main; "
            f"sys.exit(main({argv + ['-o', out]!r}))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO,
                       timeout=300)
    assert r.returncode == 0, r.stderr
    assert "no figures: matplotlib is not installed (pip install -e '.[plots]')" in r.stdout
    assert (tmp_path / "out" / "report.md").exists()
    assert not list((tmp_path / "out").glob("*.png"))


@pytest.mark.parametrize("switch, advised", [(None, False), ("1", True)])
def test_the_command_runs_numpy_without_huge_page_advice_unless_told(switch, advised):
    """The chuteviz command sets numpy's NUMPY_MADVISE_HUGEPAGE switch to 0 before numpy
    loads (first writes into large arrays can stall on huge-page compaction; see
    chuteviz/cli/__init__.py), and leaves a value the user set alone."""
    import os

    env = {k: v for k, v in os.environ.items() if k != "NUMPY_MADVISE_HUGEPAGE"}
    if switch is not None:
        env["NUMPY_MADVISE_HUGEPAGE"] = switch
    code = ("from chuteviz.cli import main\n"
            "main(['cases'])\n"
            "from numpy._core.multiarray import _get_madvise_hugepage\n"
            "print('advice', _get_madvise_hugepage())\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO,
                       env=env, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip().splitlines()[-1] == f"advice {advised}"
