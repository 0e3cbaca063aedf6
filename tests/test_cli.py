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
    # one setting given twice, two ways, with different values: which one counts is unsaid
    (["simulate", "baseline", "--equations", "as-published", "--set", "equations=consistent"],
     "equations: given twice"),
    (["resonance", "baseline", "--strouhal", "0.2", "--set", "resonance.strouhal=0.3"],
     "--strouhal and --set resonance.strouhal set the same thing"),
    # log options with no log: they would do nothing
    (["simulate", "baseline", "--compression", "zstd"], "--compression applies to a log"),
    (["simulate", "baseline", "--chunk-s", "5"], "--chunk-s applies to a log"),
    (["sweep", "examples/sweeps/payload-mass.toml", "-o", "/nonexistent-chuteviz/out",
      "--dask", "tcp://127.0.0.1:1", "--workers", "2"], "--workers applies to the local pool"),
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


class _Terminal:
    """A stand-in for stderr on a terminal (or not): records what is written."""

    def __init__(self, tty):
        self.tty, self.text = tty, ""

    def isatty(self):
        return self.tty

    def write(self, s):
        self.text += s

    def flush(self):
        pass


def test_a_long_run_shows_its_progress_on_a_terminal_only():
    """The progress line waits its delay, is rewritten in place, and is cleared at the end;
    off a terminal (a log, CI, a pipe) nothing is written."""
    from chuteviz.cli.format import RunProgress

    term, pipe = _Terminal(True), _Terminal(False)
    for stream in (term, pipe):
        quiet = RunProgress("pitch-10", stream=stream, after_s=60.0)
        quiet(10.0, 79_000.0)
        quiet.done()
        shown = RunProgress("pitch-10", stream=stream, after_s=0.0)
        shown(120.0, 45_300.0)
        shown.done()
    assert pipe.text == ""
    assert term.text.startswith("\rpitch-10: t = 120 s, altitude 45.30 km (")
    assert term.text.endswith("\r\033[K") and term.text.count("\r") == 2


def test_simulate_warns_of_a_largest_step_that_makes_the_run_long(capsys):
    """A solver.max_step_s of 1 us means billions of steps for pitch-10's 2,390 s descent:
    said before the run starts (the run itself is then the user's to stop)."""
    import chuteviz
    from chuteviz.cli.main import MANY_STEPS, _warn_step_count

    case = chuteviz.load_case("pitch-10")
    _warn_step_count(case)
    assert capsys.readouterr().err == ""
    tiny = chuteviz.load_case("pitch-10", overrides=["solver.max_step_s=1e-6"])
    _warn_step_count(tiny)
    err = capsys.readouterr().err
    # the descent takes 2390 s (the simulated pitch-10), so at least 2.39e9 steps
    assert err.startswith("warning: solver.max_step_s = 1e-06 s means about 2.")
    assert "e+09 steps or more" in err and 2390 / 1e-6 > MANY_STEPS


def test_simulate_warns_of_a_log_name_other_viewers_will_not_recognise(tmp_path):
    r = run("simulate", "pitch-10", "--set", "solver.max_time_s=2", "-o",
            str(tmp_path / "run.txt"))
    assert r.returncode == 0, r.stderr
    assert "warning: -o" in r.stderr and "by the .mcap extension" in r.stderr
    assert (tmp_path / "run.txt").read_bytes()[:8] == b"\x89MCAP0\r\n"
    # the log is known by its bytes, not its name; a recording given as a case says what it is
    r = run("resonance", str(tmp_path / "run.txt"))
    assert r.returncode == 0 and "vortex-shedding resonance" in r.stdout, r.stderr
    rrd = tmp_path / "run.rrd"
    assert run("view", str(tmp_path / "run.txt"), "-o", str(rrd)).returncode == 0
    r = run("simulate", str(rrd))
    assert r.returncode == 2 and "it looks like a Rerun recording, .rrd" in r.stderr
    # a folder is refused in one line, with no warning about its name first
    r = run("simulate", "pitch-10", "-o", str(tmp_path))
    assert r.returncode == 2
    assert r.stderr.strip() == f"chuteviz: error: {tmp_path} is a folder, not a file: give a " \
                               "file name"


@pytest.mark.parametrize("args,words", [
    (["-o", "run.png"], "-o run.png: -o writes the Rerun recording (.rrd); for a picture, use "
                        "--screenshot run.png"),
    (["--screenshot", "shot.jpg"], "--screenshot shot.jpg: the screenshot is a PNG; name it "
                                   "shot.png"),
    (["-o", "run.rrd", "--at", "100"], "--at applies to --screenshot (the time the picture "
                                       "shows); a recording or viewer opens with the whole "
                                       "run, and its time panel moves the cursor"),
])
def test_view_refuses_options_that_would_not_do_what_they_say(tmp_path, args, words):
    """A name that promises the other file, or a screenshot's time without a screenshot:
    refused before anything is read or written, so no file appears."""
    r = run("view", "no-such-log.mcap", *args, cwd=tmp_path)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert r.stderr.strip() == f"chuteviz: error: {words}"
    assert list(tmp_path.iterdir()) == []


def test_view_warns_of_a_recording_name_rerun_will_not_recognise(tmp_path):
    log = tmp_path / "run.mcap"
    assert run("simulate", "pitch-10", "--set", "solver.max_time_s=2", "-o", str(log)
               ).returncode == 0
    r = run("view", str(log), "-o", str(tmp_path / "run.bin"))
    assert r.returncode == 0, r.stderr
    assert "warning: -o" in r.stderr and "by the .rrd extension" in r.stderr
    assert (tmp_path / "run.bin").stat().st_size > 0
