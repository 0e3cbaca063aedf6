"""The README and docs/*.md run as written: every command in their code blocks, in order,
on a fresh copy of the repository, and every sample of printed output matches.

The README runs first, from scratch (its first command is the demo); then each docs page, in
the same copy, as a reader who has followed the README would. A command that the README or
an earlier page already ran, word for word, is not run again (its outputs are there, and the
overwrite rule would refuse it). A command is checked by the CLI's parser but not run when it
needs what a test machine does not have, and the page says so:

* ``# with a display`` in its comment (the native viewer, ``--live``), or a Dask scheduler;
* ``--serve-web`` (serves until stopped) and ``--connect`` (a viewer that is already running);
* the set-up commands themselves (``pip install``, ``python -m pytest``).

Benchmarks (``python benchmarks/...``) are timings, run by hand; here each is started with
``--help``, and what they check is tested by ``test_fuzz_mcap.py`` and ``test_bad_inputs.py``.
"""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import REPO

pytestmark = [pytest.mark.cli, pytest.mark.slow]

PAGES = ["README.md", *sorted(str(p.relative_to(REPO)) for p in (REPO / "docs").glob("*.md"))]
RUNNERS = ("chuteviz", "python", "rerun")
NOT_HERE = ("with a display", "with a dask scheduler")


def commands(page: str) -> list[tuple[str, str]]:
    """(command, comment) of every command line in the page's code blocks, in order;
    continuation lines (trailing backslash) joined."""
    text = (REPO / page).read_text()
    out = []
    for body in re.findall(r"```[a-z]*\n(.*?)```", text, re.S):
        body = re.sub(r"\\\n\s*", " ", body)
        for line in body.splitlines():
            cmd, _, comment = line.strip().partition("  #")
            if cmd.split(" ", 1)[0] in RUNNERS or cmd.startswith("pip "):
                out.append((cmd.strip(), comment.strip()))
    return out


def runnable(cmd: str, comment: str) -> bool:
    if cmd.startswith("pip ") or "pytest" in cmd:
        return False
    if any(w in comment.lower() for w in NOT_HERE):
        return False
    return not any(flag in cmd.split() for flag in ("--serve-web", "--connect", "--live",
                                                    "--dask"))


def printed_samples(page: str) -> list[tuple[str, str]]:
    """(command, expected output) of every "`chuteviz ...` prints:" block."""
    text = (REPO / page).read_text()
    return re.findall(r"`(chuteviz [^`]+)` prints:\s*\n\s*```\n(.*?)```", text, re.S)


def _copy(dst: Path) -> Path:
    """The repository's files (tracked and new, not ignored) without any outputs."""
    files = subprocess.run(["git", "ls-files", "-co", "--exclude-standard"], cwd=REPO,
                           capture_output=True, text=True, check=True).stdout.split()
    for f in files:
        if (REPO / f).is_file():
            (dst / f).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(REPO / f, dst / f)
    return dst


def _env() -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env["PATH"] = os.path.dirname(sys.executable) + os.pathsep + env.get("PATH", "")
    return env


def _run(cmd: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, shell=True, cwd=cwd, capture_output=True, text=True,
                          timeout=900, env=_env(), executable="/bin/bash")


def _normal(text: str) -> str:
    """Printed output with the solver's wall time, the one number that is not
    reproducible, blanked."""
    return "\n".join(re.sub(r"\d+\.\d+ s$", "<wall> s", ln.rstrip())
                     for ln in text.strip().splitlines())


def _check_parses(cmd: str) -> None:
    """A command not run here is still a valid command line."""
    words = shlex.split(cmd)
    if words[0] != "chuteviz":
        return
    from chuteviz.cli.main import build_parser

    build_parser().parse_args(words[1:])


class Reader:
    """A fresh copy of the repository and the commands run in it so far."""

    def __init__(self, work: Path):
        self.work = work
        self.ran: set[str] = set()
        self.timings: list[str] = []

    def follow(self, page: str) -> None:
        for cmd, comment in commands(page):
            if cmd.startswith("python benchmarks/"):
                cmd = cmd.split()[0] + " " + cmd.split()[1] + " --help"
            elif not runnable(cmd, comment):
                _check_parses(cmd.split("&&")[-1].strip())
                continue
            if cmd in self.ran:
                continue
            t0 = time.perf_counter()
            r = _run(cmd, self.work)
            self.timings.append(f"{time.perf_counter() - t0:6.1f} s  {page}: {cmd}")
            assert r.returncode == 0, (f"{page}: `{cmd}` exited {r.returncode}:\n"
                                       f"{r.stderr[-2000:]}")
            assert "Traceback" not in r.stderr, f"{page}: `{cmd}`:\n{r.stderr[-2000:]}"
            self.ran.add(cmd)
        for cmd, expected in printed_samples(page):
            got = _run(cmd, self.work).stdout
            assert _normal(got) == _normal(expected), \
                f"{page}: `{cmd}` printed:\n{got}\nthe page shows:\n{expected}"


@pytest.fixture(scope="module")
def reader(tmp_path_factory):
    """A fresh copy in which the README's first command's job, the demo, has run (the
    install half is what this test environment already did)."""
    import numpy as np
    from PIL import Image

    from chuteviz import telemetry

    work = _copy(tmp_path_factory.mktemp("docs") / "repo")
    r = _run("chuteviz demo", work)
    assert r.returncode == 0, r.stderr
    rec = work / "recordings"
    for name in ("pitch-10", "coning-20", "coning-trim15"):
        assert telemetry.info(rec / f"{name}.mcap").complete
        assert (rec / f"{name}.rrd").stat().st_size > 1_000_000
        if (rec / f"{name}.png").exists() or "no Vulkan" not in r.stdout:
            a = np.asarray(Image.open(rec / f"{name}.png").convert("RGB"), dtype=float)
            assert a.std() > 10.0, name   # a blank screenshot is ~0
    assert "on a machine with a display, open a recording with: rerun" in r.stdout
    reader = Reader(work)
    reader.ran |= {"chuteviz demo", "pip install -e . && chuteviz demo"}
    return reader


def test_readme_runs_in_order_and_prints_what_it_shows(reader):
    """The README on a fresh copy: the demo, then every command below it, in order."""
    assert commands("README.md")[0][0] == "pip install -e . && chuteviz demo"
    reader.follow("README.md")
    print("\n".join(reader.timings))


@pytest.mark.parametrize("page", [p for p in PAGES if p != "README.md"])
def test_docs_page_runs_in_order_after_the_readme(page, reader):
    n = len(reader.timings)
    reader.follow(page)
    print("\n".join(reader.timings[n:]))


def test_every_documented_command_is_found():
    """The extraction above sees the commands (a change of code-block format would otherwise
    make the tests pass on nothing)."""
    assert len(commands("README.md")) >= 20
    assert sum(len(commands(p)) for p in PAGES) >= 60
    assert printed_samples("README.md")
