"""The packages import downwards only: no import cycle (function-level imports counted), and
no library module importing a command-line module."""

from __future__ import annotations

import ast
from pathlib import Path

import networkx as nx

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = {
    "fuzzydrive": ROOT / "host" / "fuzzydrive",
    "fuzzydrive_sim": ROOT / "sim" / "fuzzydrive_sim",
}

#: The command-line layer: the subcommands and what only they use.
CLI = (
    "fuzzydrive.cli",
    "fuzzydrive.cliutil",
    "fuzzydrive.demo",
    "fuzzydrive.tools",
    "fuzzydrive.fuzzy.cli",
    "fuzzydrive.compiler.cli",
    "fuzzydrive.protocol.cli",
    "fuzzydrive.experiment.cli",
    "fuzzydrive.experiment.demo",
    "fuzzydrive.experiment.__main__",
    "fuzzydrive.__main__",
    "fuzzydrive_sim.cli",
    "fuzzydrive_sim.simavr_cli",
    "fuzzydrive_sim.commands",
)


def _modules() -> dict[str, Path]:
    mods: dict[str, Path] = {}
    for pkg, root in PACKAGES.items():
        for f in root.rglob("*.py"):
            parts = [pkg, *f.relative_to(root).with_suffix("").parts]
            if parts[-1] == "__init__":
                parts.pop()
            mods[".".join(parts)] = f
    return mods


MODULES = _modules()


def _resolve(name: str) -> str | None:
    while name and name not in MODULES:
        name = name.rpartition(".")[0]
    return name or None


def _imports(mod: str, path: Path) -> set[str]:
    """Our modules that ``mod`` imports, at any depth (functions, conditionals included)."""
    package = mod if path.name == "__init__.py" else mod.rpartition(".")[0]
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        names: list[str] = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                base = ".".join([*up, base] if base else up)
            names = [f"{base}.{a.name}" for a in node.names]
        for n in names:
            target = _resolve(n)
            if target is not None and target != mod:
                out.add(target)
    return out


def _graph() -> nx.DiGraph:
    g = nx.DiGraph()
    for mod, path in MODULES.items():
        g.add_node(mod)
        g.add_edges_from((mod, t) for t in _imports(mod, path))
    return g


def _is_cli(mod: str) -> bool:
    """A command-line module: listed above, or named ``cli``, ``*_cli`` or ``__main__``."""
    last = mod.rpartition(".")[2]
    listed = any(mod == c or mod.startswith(c + ".") for c in CLI)
    return listed or last in ("cli", "__main__") or last.endswith("_cli")


def test_the_graph_sees_function_level_imports() -> None:
    # logplot imports matplotlib inside plot_log, and the recorder imports the log file module
    g = _graph()
    assert g.has_edge("fuzzydrive.session.recorder", "fuzzydrive.session.logfile")
    assert g.has_edge("fuzzydrive.cli", "fuzzydrive_sim.commands")
    assert len(MODULES) > 60


def test_no_import_cycles() -> None:
    cycles = [sorted(c) for c in nx.strongly_connected_components(_graph()) if len(c) > 1]
    assert cycles == []


def test_library_modules_do_not_import_the_command_line() -> None:
    g = _graph()
    upward = sorted((a, b) for a, b in g.edges if not _is_cli(a) and _is_cli(b))
    assert upward == []


def test_errors_is_a_leaf_and_fuzzy_does_not_need_the_compiler() -> None:
    g = _graph()
    assert list(g.successors("fuzzydrive.errors")) == []
    assert not any(
        b.startswith("fuzzydrive.compiler") for a, b in g.edges if a.startswith("fuzzydrive.fuzzy")
    )
    session = [b for a, b in g.edges if a.startswith("fuzzydrive.session")]
    assert not any(b.startswith(("fuzzydrive.tools", "fuzzydrive.experiment")) for b in session)
