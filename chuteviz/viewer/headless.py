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
from chuteviz.simulation.pool import die_with_parent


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


LOOPBACK = "127.0.0.1"


def is_loopback(address: str) -> bool:
    """Whether ``address`` (an IP or host name) only accepts connections from this machine."""
    import ipaddress

    if address == "localhost":
        return True
    try:
        return ipaddress.ip_address(address).is_loopback
    except ValueError:
        return False


def bound_executable(bind: str = LOOPBACK) -> str:
    """The viewer binary, made to listen on ``bind`` only.

    The rerun-sdk 0.41 calls that start a viewer (``rr.spawn``, ``ViewerClient.spawn``) have
    no bind address and listen on 0.0.0.0. Its command line has ``--bind``, so on POSIX this
    returns a two-line wrapper script that passes it (written once per address under the
    temporary folder); on Windows the binary itself, which keeps rerun's default.
    """
    exe = rerun_executable()
    if os.name != "posix":
        return exe
    import hashlib
    import shlex

    folder = Path(tempfile.gettempdir()) / (
        f"chuteviz-rerun-{os.getuid()}-" + hashlib.sha1(f"{exe}|{bind}".encode()).hexdigest()[:10])
    wrapper = folder / "rerun"
    text = f'#!/bin/sh\nexec {shlex.quote(exe)} --bind {shlex.quote(bind)} "$@"\n'
    if not wrapper.exists() or wrapper.read_text() != text:
        folder.mkdir(mode=0o700, parents=True, exist_ok=True)
        tmp = folder / f"rerun.{os.getpid()}"
        tmp.write_text(text)
        tmp.chmod(0o755)
        tmp.replace(wrapper)
    return str(wrapper)


def _listening(host: str, port: int) -> bool:
    try:
        with socket.create_connection((host, port), timeout=0.3):
            return True
    except OSError:
        return False


def _connect_host(bind: str) -> str:
    """The address to connect to a server bound to ``bind`` (any-address means loopback)."""
    return LOOPBACK if bind in ("0.0.0.0", "::") else bind


def _wait_listening(proc, host: str, port: int, timeout_s: float, settle_s: float = 0.0):
    """True once ``proc`` listens on host:port and is still alive ``settle_s`` later; False
    if it exits first; None if neither happens within ``timeout_s``."""
    deadline = time.time() + timeout_s
    while time.time() < deadline:
        if proc.poll() is not None:
            return False
        if _listening(host, port):
            time.sleep(settle_s)
            return proc.poll() is None
        time.sleep(0.2)
    return None


def serve_web(bind: str = LOOPBACK, grpc_port: int = 9876, web_port: int = 9090):
    """A web viewer and its gRPC server, listening on ``bind`` only: the rerun command line
    (``--serve-web --bind``), since the SDK's ``serve_grpc``/``serve_web_viewer`` cannot
    choose the address. Returns (process, gRPC URL for the SDK, viewer URL)."""
    import subprocess

    proc = subprocess.Popen([rerun_executable(), "--serve-web", "--bind", bind, "--port",
                             str(grpc_port), "--web-viewer-port", str(web_port)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            env={**os.environ, "RUST_LOG": "error"},
                            preexec_fn=die_with_parent if os.name == "posix" else None)
    host = _connect_host(bind)
    up = _wait_listening(proc, host, grpc_port, 20.0)
    if up is False:
        raise ChutevizError(f"the web viewer did not start on {bind}:{grpc_port}/"
                            f"{web_port} (exit {proc.returncode}); is a port in use?")
    if up is None:
        proc.terminate()
        raise ChutevizError(f"the web viewer did not answer on {host}:{grpc_port} within 20 s")
    return proc, f"rerun+http://{host}:{grpc_port}/proxy", f"http://{host}:{web_port}"


def spawn_viewer(bind: str = LOOPBACK, port: int = 9876, timeout_s: float = 20.0) -> str:
    """A native viewer listening on ``bind``:``port`` (one already there is reused), as
    ``rr.spawn`` does, but one that fails to start (no usable display) is an error naming
    why, not a wait for ever. Returns the gRPC URL to connect to."""
    import subprocess

    host = _connect_host(bind)
    url = f"rerun+http://{host}:{port}/proxy"
    if _listening(host, port):
        return url
    log = tempfile.TemporaryFile()
    proc = subprocess.Popen([bound_executable(bind), "--port", str(port)],
                            stdout=subprocess.DEVNULL, stderr=log, start_new_session=True)
    # it may still fail to open its window just after binding: alive 0.5 s later counts
    up = _wait_listening(proc, host, port, timeout_s, settle_s=0.5)
    if up:
        return url
    if up is None:
        proc.terminate()
        raise ChutevizError(f"the Rerun viewer did not listen on {host}:{port} within "
                            f"{timeout_s:g} s")
    proc.wait()
    log.seek(0)
    lines = [ln for ln in log.read().decode("utf-8", "replace").splitlines() if ln.strip()]
    why = lines[-1][-160:] if lines else f"exit code {proc.returncode}"
    raise ChutevizError(f"the Rerun viewer could not start ({why}); with no usable display, "
                        "write a log with -o FILE.mcap and view it later, or send to a running "
                        "viewer with --connect URL")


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
    tab: str = ""


@dataclass
class RenderReport:
    """What the headless viewer showed."""

    png: Path
    views: list[ViewShot] = field(default_factory=list)
    tabs: dict[str, Path] = field(default_factory=dict)   # tab name -> its PNG
    settled_after: int = 0   # screenshots taken until two in a row were identical


def _tabs(viewer):
    """(blueprint, container path, [(tab path, tab name)]) of the layout's top Tabs."""
    bp = viewer.get_blueprint()
    entries = bp.blueprint
    root = entries.get("/viewport", {}).get("ViewportBlueprint", {}).get("root_container")
    key = f"/container/{root}"
    box = entries.get(key, {}).get("ContainerBlueprint", {})
    if box.get("container_kind") != "Tabs":
        return bp, None, []
    names = []
    for child in box.get("contents", []):
        item = entries.get("/" + child.lstrip("/"), {})
        name = (item.get("ContainerBlueprint") or item.get("ViewBlueprint") or {}).get(
            "display_name", child.rsplit("/", 1)[-1])
        names.append((child, name))
    return bp, key, names


def _show_tab(viewer, bp, key, child) -> None:
    entries = {k: dict(v) for k, v in bp.blueprint.items()}
    entries[key] = {"ContainerBlueprint": {**entries[key]["ContainerBlueprint"],
                                           "active_tab": child}}
    viewer.set_blueprint(entries, store_id=bp.store_id)


def _settled_shot(viewer, timeout_s: float = 90.0, min_shots: int = 3) -> tuple[bytes, int]:
    """A screenshot once the picture has stopped changing: two in a row identical (data
    loads and plots are computed lazily, in the background; a fixed wait catches them
    half-drawn). Returns the PNG bytes and the number of shots it took."""
    deadline = time.time() + timeout_s
    last, n = None, 0
    while True:
        shot = viewer.take_screenshot()
        n += 1
        if shot == last and n >= min_shots:
            return shot, n
        if time.time() > deadline:
            raise ChutevizError(f"the headless viewer's picture did not settle within "
                                f"{timeout_s:g} s")
        last = shot
        time.sleep(0.5)


def _safe(name: str) -> str:
    return "".join(ch if ch.isalnum() else "_" for ch in name).strip("_")[:60]


def render(rrd: str | Path, png: str | Path, *, at_time_s: float | None = None,
           view_dir: str | Path | None = None, all_tabs: bool = False) -> RenderReport:
    """Open a recording in a headless viewer and save a screenshot of the whole layout, once
    the recording has loaded and the picture has settled (the same picture every time).

    Parameters
    ----------
    rrd, png : paths of the recording and the PNG to write
    at_time_s : sim_time to show (default: where the recording's time cursor starts)
    view_dir : also save one PNG per view here, named after the views
    all_tabs : also save each further tab of the layout as ``<png stem>-<tab>.png``

    Raises
    ------
    ChutevizError
        If no Vulkan driver is installed, or the picture does not settle.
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
                            executable_path=bound_executable()) as viewer:
        viewer.open(str(rrd))
        deadline = time.time() + 120
        while time.time() < deadline and viewer.get_state().loading:
            time.sleep(0.2)
        if at_time_s is not None:
            viewer.set_time("sim_time", duration=at_time_s, play_state="paused")
        bp, key, tabs = _tabs(viewer)
        seen: dict[str, ViewShot] = {}
        shots = [("", png)]
        if all_tabs and key is not None:
            shots += [(child, png.with_name(f"{png.stem}-{_safe(name).lower()}.png"))
                      for child, name in tabs[1:]]
        for child, out in shots:
            if child:
                _show_tab(viewer, bp, key, child)
            shot, n = _settled_shot(viewer)
            report.settled_after = max(report.settled_after, n)
            out.write_bytes(shot)
            tab = next((name for c, name in tabs if c == child), tabs[0][1] if tabs else "")
            if child:
                report.tabs[tab] = out
            for view in viewer.get_state().views:
                vs = seen.setdefault(str(view.view_id), ViewShot(view.name, view.view_class, []))
                if view_dir is None or vs.png is not None:
                    vs.reports = vs.reports or list(view.reports)
                    continue
                target = Path(view_dir).resolve() / f"{len(seen):02d}-{_safe(view.name)}.png"
                target.parent.mkdir(parents=True, exist_ok=True)
                try:
                    target.write_bytes(viewer.take_screenshot(view.view_id))
                except ConnectionError:   # a view in a tab that is not showing
                    continue
                vs.png, vs.tab, vs.reports = target, tab, list(view.reports)
        viewer.quit()
    report.views = list(seen.values())
    return report
