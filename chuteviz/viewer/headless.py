"""Finding the viewer, and rendering recordings to PNG with no display (Mesa lavapipe)."""

from __future__ import annotations

import glob
import os
import shutil
import socket
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

from chuteviz.errors import ChutevizError


def rerun_executable() -> str:
    """The Rerun viewer binary shipped with rerun-sdk (works without an activated venv)."""
    try:
        import rerun_cli

        exe = Path(rerun_cli.__file__).parent / "rerun"
        if exe.exists():
            return str(exe)
    except ImportError:
        pass
    found = shutil.which("rerun", path=os.path.dirname(sys.executable)) or shutil.which("rerun")
    if not found:
        raise ChutevizError("the Rerun viewer was not found; reinstall with pip install -e .")
    return found


def has_display() -> bool:
    """Whether a native viewer window can be opened."""
    if sys.platform in ("darwin", "win32"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def vulkan_available() -> bool:
    """Whether a Vulkan driver (e.g. Mesa's software lavapipe) is installed for headless use."""
    if os.environ.get("VK_ICD_FILENAMES") or os.environ.get("VK_DRIVER_FILES"):
        return True
    dirs = ("/usr/share/vulkan/icd.d", "/etc/vulkan/icd.d", "/usr/local/share/vulkan/icd.d")
    return any(glob.glob(os.path.join(d, "*.json")) for d in dirs)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@dataclass
class ViewShot:
    name: str
    view_class: str
    reports: list
    png: Path | None = None


@dataclass
class RenderReport:
    """What the headless viewer showed."""

    png: Path
    views: list[ViewShot] = field(default_factory=list)


def render(rrd: str | Path, png: str | Path, *, at_time_s: float | None = None,
           view_dir: str | Path | None = None, settle_s: float = 4.0) -> RenderReport:
    """Open a recording in a headless viewer and save a screenshot of the whole layout.

    Parameters
    ----------
    rrd, png : paths of the recording and the PNG to write
    at_time_s : sim_time to show (default: where the recording's time cursor starts)
    view_dir : also save one PNG per view here, named after the views
    settle_s : seconds to let the data load and render (lavapipe is slow)

    Raises
    ------
    ChutevizError
        If no Vulkan driver is installed.
    """
    if not vulkan_available():
        raise ChutevizError("headless rendering needs a Vulkan driver: "
                            "apt-get install -y mesa-vulkan-drivers")
    from rerun.experimental import ViewerClient

    os.environ.setdefault("XDG_RUNTIME_DIR", tempfile.mkdtemp(prefix="chuteviz-xdg-"))
    os.environ.setdefault("RUST_LOG", "error")  # the viewer's start-up chatter is not for users
    report = RenderReport(Path(png))  # as given; the viewer process needs absolute paths
    rrd, png = Path(rrd).resolve(), Path(png).resolve()
    png.parent.mkdir(parents=True, exist_ok=True)
    with ViewerClient.spawn(headless=True, port=free_port(), hide_welcome_screen=True,
                            executable_path=rerun_executable()) as viewer:
        viewer.open(str(rrd))
        deadline = time.time() + 60
        while time.time() < deadline and getattr(viewer.get_state(), "loading", False):
            time.sleep(0.2)
        if at_time_s is not None:
            viewer.set_time("sim_time", duration=at_time_s, play_state="paused")
        time.sleep(settle_s)
        viewer.save_screenshot(str(png))
        state = viewer.get_state()
        for view in state.views:
            shot = ViewShot(view.name, view.view_class, list(view.reports))
            if view_dir is not None:
                safe = "".join(ch if ch.isalnum() else "_" for ch in view.name).strip("_")
                out = Path(view_dir).resolve() / f"{safe[:60]}.png"
                out.parent.mkdir(parents=True, exist_ok=True)
                viewer.save_screenshot(str(out), view.view_id)
                shot.png = out
            report.views.append(shot)
        viewer.quit()
    return report
