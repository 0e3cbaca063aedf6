"""Following the README and docs/*.md as a reader would: the commands of their code blocks,
run in order in one fresh copy of the repository (tests/test_docs.py has the rules).

``reader`` (a session fixture in conftest.py) is that copy. Tests that check what a
documented command wrote ask it for that command (``reader.run_once``), so the command runs
once in the whole suite whichever test needs it first.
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

REPO = Path(__file__).resolve().parents[1]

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
        self.ran: dict[str, subprocess.CompletedProcess] = {}
        self.timings: list[str] = []

    def run_once(self, cmd: str, page: str = "") -> subprocess.CompletedProcess:
        """Run a documented command here unless it already ran; its first result."""
        if cmd not in self.ran:
            t0 = time.perf_counter()
            r = _run(cmd, self.work)
            self.timings.append(f"{time.perf_counter() - t0:6.1f} s  {page}: {cmd}")
            assert r.returncode == 0, (f"{page}: `{cmd}` exited {r.returncode}:\n"
                                       f"{r.stderr[-2000:]}")
            assert "Traceback" not in r.stderr, f"{page}: `{cmd}`:\n{r.stderr[-2000:]}"
            self.ran[cmd] = r
        return self.ran[cmd]

    def follow(self, page: str) -> None:
        for cmd, comment in commands(page):
            if cmd.startswith("python benchmarks/"):
                cmd = cmd.split()[0] + " " + cmd.split()[1] + " --help"
            elif not runnable(cmd, comment):
                _check_parses(cmd.split("&&")[-1].strip())
                continue
            self.run_once(cmd, page)
        for cmd, expected in printed_samples(page):
            got = _run(cmd, self.work).stdout
            assert _normal(got) == _normal(expected), \
                f"{page}: `{cmd}` printed:\n{got}\nthe page shows:\n{expected}"


def make_reader(folder: Path) -> Reader:
    """A fresh copy in which the README's first command's job, the demo, has run (the
    install half is what this test environment already did)."""
    import numpy as np
    from PIL import Image

    from chuteviz import telemetry

    work = _copy(folder / "repo")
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
    reader.ran["chuteviz demo"] = reader.ran["pip install -e . && chuteviz demo"] = r
    return reader


