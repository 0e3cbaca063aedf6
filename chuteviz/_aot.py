"""Compiled kernels built ahead of time, so that a process can run them without numba.

Importing numba and initialising its compiler costs about a second per process on a small
machine, whatever the kernel (``benchmarks/bench_startup.py`` measures it): most of what a
``chuteviz simulate`` took. So the first run that compiles the kernels with numba
(:func:`chuteviz.simulation.ensure_compiled`) also builds, with ``numba.pycc``, one
extension module per :class:`Kernel`: the integrator (:mod:`chuteviz.physics.dynamics`) and
the MCAP wire codec (:mod:`chuteviz.telemetry._wire`). Later processes load them and never
import numba; each kernel module then binds its entry points to its compiled module. The
compiled functions are numba's own, from the same source, called through thin wrappers: the
outputs are the same to the bit (``tests/test_aot.py``).

A module's name carries a hash of everything that decides its code: the kernel's source
files, this file, numba's and numpy's versions, the Python ABI and the machine. An edited
source or an upgraded numba therefore never loads a stale module; the next compiling run
builds a new one and removes the old. ``CHUTEVIZ_AOT=0`` turns all of this off (numba's JIT
only). Building needs a C compiler and Python's headers (numba.pycc links with them);
without them the kernels stay on the JIT, and nothing else changes.

The compiled module's own argument wrappers check nothing: an array of the wrong dtype, a
strided view or a Fortran-ordered table would be read raw, as garbage. :func:`checked`
entry points therefore check every array argument against the kernel's declaration first.
"""

from __future__ import annotations

import hashlib
import importlib.machinery
import importlib.util
import os
import platform
import shutil
import sys
import sysconfig
import tempfile
import warnings
import weakref
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

_PACKAGE = Path(__file__).resolve().parent


@dataclass(frozen=True)
class Arr:
    """An array argument: dtype, dimensions, layout ("C" contiguous or "A" any strides),
    whether the kernel writes it (then it must be writeable), and whether numba types it
    read-only (buffers made from ``bytes``)."""

    dtype: Any
    ndim: int
    layout: str = "C"
    written: bool = False
    readonly: bool = False


@dataclass(frozen=True)
class Kernel:
    """A compiled module's declaration.

    ``sources`` are the files (relative to the package) whose text decides the compiled
    code; ``entry_points`` maps each function the Python side calls to (return type,
    argument types). A type is a scalar ("f8", "i8", "u8", "b1"), an :class:`Arr`, or a
    tuple of types (a tuple argument or return value); a return type may be "void".
    """

    name: str
    sources: tuple[str, ...]
    entry_points: dict


def enabled() -> bool:
    """False when ``CHUTEVIZ_AOT=0`` (numba's JIT only)."""
    return os.environ.get("CHUTEVIZ_AOT", "1").strip().lower() not in ("0", "false", "no",
                                                                        "off")


def _numba_version_text() -> bytes:
    spec = importlib.util.find_spec("numba")  # locates numba without importing it
    if spec is None or spec.origin is None:
        return b"no numba"
    try:
        return (Path(spec.origin).parent / "_version.py").read_bytes()
    except OSError:
        return spec.origin.encode()


def key(kernel: Kernel, package: Path | None = None) -> str:
    """Hash of what decides ``kernel``'s compiled code (see the module docstring)."""
    root = _PACKAGE if package is None else package
    h = hashlib.sha256(repr((kernel.name, kernel.entry_points)).encode())
    for name in (*kernel.sources, "_aot.py"):
        h.update((root / name).read_bytes())
    h.update(_numba_version_text())
    for part in (np.__version__, sys.implementation.cache_tag, sys.version,
                 platform.machine(), platform.system()):
        h.update(part.encode())
    return h.hexdigest()[:16]


def cache_dir() -> Path:
    """Where the modules live: ``$NUMBA_CACHE_DIR/chuteviz`` if set, else beside numba's own
    in-tree cache (``chuteviz/__pycache__``) if writable, else the user's cache."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return Path(os.environ["NUMBA_CACHE_DIR"]) / "chuteviz"
    tree = _PACKAGE / "__pycache__"
    if os.access(tree if tree.is_dir() else _PACKAGE, os.W_OK):
        return tree
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "chuteviz"


def _module_name(kernel: Kernel, k: str) -> str:
    return f"_chuteviz_{kernel.name}_{k}"


def module_path(kernel: Kernel, k: str | None = None) -> Path:
    """The compiled module's file for the current sources (or the key ``k``)."""
    suffix = sysconfig.get_config_var("EXT_SUFFIX") or ".so"
    return cache_dir() / (_module_name(kernel, key(kernel) if k is None else k) + suffix)


def failure_marker(kernel: Kernel, k: str | None = None) -> Path:
    """The file a failed build leaves, holding the reason (delete it to try again)."""
    path = module_path(kernel, k)
    return path.with_name(path.name + ".failed")


def load(kernel: Kernel):
    """The compiled module for the current sources, or None (none built yet, disabled, or
    it does not load)."""
    if not enabled():
        return None
    k = key(kernel)
    path = module_path(kernel, k)
    if not path.is_file():
        return None
    name = _module_name(kernel, k)
    try:
        loader = importlib.machinery.ExtensionFileLoader(name, str(path))
        spec = importlib.util.spec_from_file_location(name, str(path), loader=loader)
        module = importlib.util.module_from_spec(spec)
        loader.exec_module(module)
    except (ImportError, OSError):
        return None
    if not all(hasattr(module, n) for n in kernel.entry_points):
        return None
    return module


def no_jit(*args, **kwargs):
    """Stands in for ``numba.njit`` when the compiled module is loaded: the kernel's
    functions stay plain Python (not called in that process, bar the few the Python side
    uses directly)."""
    if len(args) == 1 and callable(args[0]) and not kwargs:
        return args[0]
    return lambda f: f


_registered = []


def register_jitable(*functions) -> None:
    """``numba.extending.register_jitable`` each function once per process (a JIT twin runs
    the same registrations; a second would make numba's overloads ambiguous)."""
    from numba.extending import register_jitable as register

    for f in functions:
        if f not in _registered:
            register(f)
            _registered.append(f)


# checked entry points ----------------------------------------------------------------------

def _check(name: str, i: int, a, spec) -> None:
    if isinstance(spec, tuple):
        if not (isinstance(a, tuple) and len(a) == len(spec)):
            raise TypeError(f"{name}: argument {i} must be a tuple of {len(spec)} arrays")
        for b, s in zip(a, spec):
            _check(name, i, b, s)
        return
    if not (isinstance(a, np.ndarray) and a.dtype == spec.dtype and a.ndim == spec.ndim
            and (spec.layout != "C" or a.flags.c_contiguous)
            and (a.flags.writeable or not spec.written)):
        what = ("writeable " if spec.written else "") + \
            ("C-contiguous " if spec.layout == "C" else "")
        raise TypeError(f"{name}: argument {i} must be a {what}{spec.ndim}-D "
                        f"{np.dtype(spec.dtype).name} array (the ahead-of-time kernel reads "
                        f"it raw), not {getattr(a, 'dtype', type(a).__name__)} "
                        f"{getattr(a, 'shape', '')}")


def _dead():
    return None


def checked(module, kernel: Kernel, name: str):
    """The compiled entry point ``name`` of ``module``, with its array arguments checked
    against ``kernel``'s declaration (an argument that is the same array object as in the
    previous call, or a tuple of the same arrays, is not checked again: a run passes the
    same arrays segment after segment; the references are weak, so nothing is kept alive).
    The wrapper is generated with one line per array argument: about 0.06 us for an array
    seen in the previous call, 0.5 us for one checked."""
    f = getattr(module, name)
    specs = kernel.entry_points[name][1]
    last = [_dead] * len(specs)        # weak reference to each argument of the last call
    last_tuple = [()] * len(specs)     # weak references to a tuple argument's arrays
    ndarray = np.ndarray

    def admit(i, a):
        _check(name, i, a, specs[i])  # raises, saying what was expected
        last[i] = weakref.ref(a)

    def admit_tuple(i, a):
        refs = last_tuple[i]
        if type(a) is tuple and len(a) == len(refs) and all(r() is b for r, b in zip(refs, a)):
            return
        _check(name, i, a, specs[i])
        last_tuple[i] = (tuple(weakref.ref(b) for b in a)
                         if all(isinstance(b, ndarray) for b in a) else ())

    checks = [f"if last[{i}]() is not a{i}: admit({i}, a{i})" if isinstance(spec, Arr)
              else f"admit_tuple({i}, a{i})" for i, spec in enumerate(specs)
              if isinstance(spec, (Arr, tuple))]
    call = _wrapper(name, f, len(specs), True, checks,
                    {"last": last, "admit": admit, "admit_tuple": admit_tuple})
    call.__doc__ = f"{name}, compiled ahead of time (arguments checked)."
    return call


# building ----------------------------------------------------------------------------------

def _numba_type(spec):
    from numba import types
    from numba.np.numpy_support import from_dtype

    if isinstance(spec, str):
        return getattr(types, {"f8": "float64", "i8": "int64", "b1": "boolean",
                               "u8": "uint64"}[spec])
    if isinstance(spec, tuple):
        inner = [_numba_type(s) for s in spec]
        return types.UniTuple(inner[0], len(inner)) if len(set(inner)) == 1 \
            else types.Tuple(inner)
    return types.Array(from_dtype(np.dtype(spec.dtype)), spec.ndim, spec.layout,
                       readonly=spec.readonly)


def _signature(ret, args) -> Any:
    from numba import types

    ret_type = types.void if ret == "void" else _numba_type(ret)
    return ret_type(*[_numba_type(a) for a in args])


def _wrapper(name: str, target, nargs: int, returns: bool, first=(), names=None):
    """A plain function ``name(a0, ..., a{n-1})`` that runs the statements ``first`` (with
    ``names`` in scope), then calls ``target``. For a build, ``target`` is a numba
    dispatcher, so pycc compiles the callee with its own options: the code is the JIT's;
    :func:`checked` puts its argument checks first."""
    params = ", ".join(f"a{i}" for i in range(nargs))
    body = [*first, f"return target({params})" if returns else f"target({params})"]
    scope = {**(names or {}), "target": target}
    exec(f"def {name}({params}):\n" + "".join(f"    {line}\n" for line in body),  # noqa: S102
         scope)  # a fixed template: argument names and the given statements only
    return scope[name]


def build(kernel: Kernel, jit_module) -> Path | None:
    """Compile ``kernel``'s entry points, taken from ``jit_module`` (its module on numba's
    JIT), into the cache; return the module's path, or None if it cannot be built here (no
    C compiler, pycc missing, a read-only cache, a failed compile: a marker then holds the
    reason and the build is not retried for these sources). Removes the kernel's modules of
    other keys. Safe against concurrent builds (atomic rename)."""
    if not enabled():
        return None
    k = key(kernel)
    target = module_path(kernel, k)
    failed = failure_marker(kernel, k)
    if target.is_file():
        return target
    if failed.exists():
        return None
    if shutil.which(os.environ.get("CC", "gcc")) is None and shutil.which("cc") is None:
        return None  # no C compiler
    if not (Path(sysconfig.get_paths()["include"]) / "Python.h").is_file():
        return None  # no Python headers (python3-dev)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # pycc's pending-deprecation notice
            from numba.pycc import CC
        target.parent.mkdir(parents=True, exist_ok=True)
    except (ImportError, OSError):
        return None
    try:
        with tempfile.TemporaryDirectory(dir=target.parent) as tmp:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                cc = CC(_module_name(kernel, k))
                cc.output_dir = tmp
                cc.verbose = False
                for n, (ret, args) in kernel.entry_points.items():
                    f = _wrapper(n, getattr(jit_module, n), len(args), ret != "void")
                    cc.export(n, _signature(ret, args))(f)
                cc.compile()
            os.replace(Path(tmp) / target.name, target)
    except Exception as e:  # noqa: BLE001 - any failure leaves the JIT in charge, as before
        try:
            failed.write_text(f"{type(e).__name__}: {e}\n")
        except OSError:
            pass
        return None
    for old in target.parent.glob(f"_chuteviz_{kernel.name}_*"):
        if not old.name.startswith(target.name):
            try:
                old.unlink()
            except OSError:
                pass
    return target


def build_missing(module) -> Path | None:
    """For a kernel module (its ``AOT`` declaration, its ``_COMPILED`` module or None) that
    runs on numba's JIT in this process: :func:`build` its ahead-of-time module for later
    processes. Nothing (None) when the compiled module is loaded already."""
    if module._COMPILED is not None:
        return None
    return build(module.AOT, module)


# building in child processes --------------------------------------------------------------

#: Every kernel module, grouped for :func:`build_in_children`: each group is built in turn by
#: one child process. The linear model alone takes longest (about 2 min here; it compiles the
#: integrator's right-hand side into its Jacobian), so it has a group of its own, beside the
#: integrator and the codec (about 1 min together).
KERNEL_GROUPS = (("chuteviz.physics.linear",),
                 ("chuteviz.physics.dynamics", "chuteviz.telemetry._wire"))

_CHILD = ("import sys; from chuteviz._aot import _build_child; "
          "sys.exit(_build_child(sys.argv[1:]))")


def _build_child(names) -> int:
    """In a child process: import each kernel module (on numba's JIT where its compiled
    module is missing) and :func:`build_missing` what is missing. Exit status 0 when every
    module is built."""
    import importlib

    ok = True
    for name in names:
        module = importlib.import_module(name)
        ok &= module._COMPILED is not None or build_missing(module) is not None
    return 0 if ok else 1


def build_in_children(groups=KERNEL_GROUPS, workers: int | None = None) -> bool:
    """Build the missing ahead-of-time modules of the kernel modules in ``groups`` (names),
    each group in a child process of its own, ``workers`` of them at once (default: the
    CPUs this process may use, at most one per group; with one, a single child builds them
    all in turn). True when every module is built.

    The children start from nothing, so the modules they build are numba's code for the
    current sources, as :func:`build` in this process would make (it is the same function).
    Nothing is printed (a child's output is discarded); a failed build leaves its marker, as
    in-process. Ctrl-C stops the children too."""
    import signal
    import subprocess
    import time

    if not enabled():
        return False
    if workers is None:
        from chuteviz.simulation.pool import available_cpus  # the stdlib only: no kernel

        workers = available_cpus()
    if workers <= 1:
        groups = (tuple(n for g in groups for n in g),)
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(_PACKAGE.parent),
                                         *filter(None, [env.get("PYTHONPATH")])])
    pending, running, ok = list(groups), [], True
    try:
        while pending or running:
            while pending and len(running) < max(1, workers):
                running.append(subprocess.Popen(
                    [sys.executable, "-c", _CHILD, *pending.pop(0)], env=env,
                    stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                    stderr=subprocess.DEVNULL))
            while all(c.poll() is None for c in running):
                time.sleep(0.05)
            done = [c for c in running if c.returncode is not None]
            ok &= all(c.returncode == 0 for c in done)
            running = [c for c in running if c.returncode is None]
    finally:  # interrupted: no child left building behind us
        for c in running:   # as Ctrl-C does: a child then removes its temporary folder
            c.send_signal(signal.SIGINT)
        deadline = time.monotonic() + 10.0
        for c in running:
            try:
                c.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:   # deep in a compile: stop it outright
                c.kill()
                c.wait()
    return ok


#: The kernel modules that have a JIT twin, importable by name as ``<module>_jit``: numba's
#: cache records the module of every function compiled into a cached one, and imports it by
#: that name when it loads the cache, in whatever process (one on the JIT, too).
TWINNED = ("chuteviz.physics.dynamics", "chuteviz.physics.linear", "chuteviz.telemetry._wire")


class _TwinLoader(importlib.machinery.SourceFileLoader):
    def exec_module(self, module):
        module._JIT_TWIN = True  # the module then compiles with numba whatever is built
        super().exec_module(module)


class _TwinFinder:
    """Finds ``<kernel module>_jit``: the kernel module's own source, run again on the JIT."""

    @staticmethod
    def find_spec(name, path=None, target=None):
        if not name.endswith("_jit") or name[:-4] not in TWINNED:
            return None
        base = importlib.util.find_spec(name[:-4])
        if base is None or base.origin is None:
            return None
        return importlib.util.spec_from_file_location(
            name, base.origin, loader=_TwinLoader(name, base.origin))


if not any(isinstance(f, _TwinFinder) for f in sys.meta_path):
    sys.meta_path.append(_TwinFinder())


def jit_twin(module):
    """``module`` (a kernel module) itself if it runs on numba's JIT, else its twin
    ``<module>_jit``, the same source run again on the JIT: for compiled code that calls its
    functions (e.g. :mod:`chuteviz.physics.linear`, which needs numba's dispatchers, not the
    compiled module's entry points), and for building."""
    if module._COMPILED is None:
        return module
    return importlib.import_module(module.__name__ + "_jit")
