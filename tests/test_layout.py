"""The package layout of docs/architecture.md, checked on every import statement: each
stage imports only the stages it is allowed to, and only the viewer imports rerun."""

from __future__ import annotations

import ast

from conftest import REPO

PKG = REPO / "chuteviz"

#: stage -> the stages it may import (besides itself and the shared base modules)
ALLOWED = {
    "physics": set(),
    "case": set(),
    "simulation": {"physics", "case", "analysis.metrics", "analysis.run_metrics"},  # summary()
    "telemetry": {"physics", "case", "simulation"},
    "analysis": {"physics", "case", "simulation"},
    "studies": {"physics", "case", "simulation", "analysis", "telemetry", "reports"},
    "reports": {"physics", "case", "simulation", "analysis", "studies", "telemetry", "viewer",
                "sensors", "reconstruction"},
    "viewer": {"physics", "case", "simulation", "analysis", "telemetry"},
    "sensors": {"physics", "case", "simulation"},
    "reconstruction": {"physics", "case", "simulation", "sensors", "analysis"},
    "cli": {"physics", "case", "simulation", "analysis", "studies", "reports", "telemetry",
            "viewer", "sensors", "reconstruction"},
}
BASE = {"chuteviz", "chuteviz._aot", "chuteviz.errors", "chuteviz.csvtable", "chuteviz._lazy",
        "chuteviz.overwrite", "chuteviz.labels", "chuteviz.models", "chuteviz.registry",
        "chuteviz.epoch"}


def _stage(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ""


def _imports(path):
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            yield node.module, [a.name for a in node.names]
        elif isinstance(node, ast.Import):
            for a in node.names:
                yield a.name, []


def test_every_stage_imports_only_the_stages_above_it():
    bad = []
    for path in sorted(PKG.rglob("*.py")):
        rel = path.relative_to(REPO).with_suffix("")
        own = ".".join(rel.parts)
        stage = _stage(own)
        if stage in ("__init__", "__main__", "errors", "csvtable", "_lazy", "_aot", "overwrite",
                     "data", "labels", "models", "registry", "epoch"):
            continue
        allowed = ALLOWED[stage]
        for module, names in _imports(path):
            if not module.startswith("chuteviz") or module in BASE and module != "chuteviz":
                continue
            # "from chuteviz.analysis import metrics" names the module chuteviz.analysis.metrics
            targets = [f"{module}.{n}" for n in names] if names else [module]
            for target in targets:
                other = _stage(target)
                if target in BASE or other in ("", stage, "__version__", "_aot"):
                    continue
                if other in allowed or ".".join(target.split(".")[1:3]) in allowed:
                    continue
                bad.append(f"{own} imports {target}")
    assert not bad, "\n".join(bad)


def test_only_the_viewer_imports_rerun():
    users = {str(p.relative_to(REPO)) for p in PKG.rglob("*.py")
             for module, _ in _imports(p) if module.split(".")[0] == "rerun"}
    assert users and all(u.startswith("chuteviz/viewer/") for u in users), sorted(users)


def test_every_package_exports_its_names_under_their_real_names():
    """Each package of chuteviz has an ``__all__``; every name in it resolves, and a
    function or class exported is the one of that name (no aliases: ``resonance_report``
    is ``analysis.resonance.resonance_report``), a module is that submodule."""
    import importlib
    import types

    for init in sorted(PKG.rglob("__init__.py")):
        package = ".".join(init.relative_to(REPO).parent.parts)
        mod = importlib.import_module(package)
        assert isinstance(getattr(mod, "__all__", None), list), f"{package} has no __all__"
        for name in mod.__all__:
            obj = getattr(mod, name)
            if isinstance(obj, types.ModuleType):
                assert obj.__name__ == f"{package}.{name}", (package, name)
            elif isinstance(obj, (type, types.FunctionType)):
                assert obj.__name__ == name, f"{package}.{name} is {obj.__name__}"
