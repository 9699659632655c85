"""The package's layers import only downwards (README "Layout"): every import statement of
every module, function-level ones included, read from the source with ``ast``."""

from __future__ import annotations

import ast
from pathlib import Path

import raven_gym

#: Bottom to top, as the README lists them (the private helpers first).
LAYERS = ("_angles", "_validation", "_versions", "config", "cluster", "metrics", "planning",
          "robot", "envs", "baselines", "training", "evaluation", "viz", "results")


def _imports(path: Path) -> set[str]:
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.add(node.module)
    return {n for n in out if n.startswith("raven_gym.")}


def test_every_module_imports_only_from_its_own_layer_or_below() -> None:
    root = Path(raven_gym.__file__).parent
    seen, upward = set(), []
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root)
        if rel.parts == ("__init__.py",):
            continue
        own = rel.parts[0].removesuffix(".py")
        assert own in LAYERS, f"{rel}: module outside the listed layers"
        seen.add(own)
        for name in _imports(path):
            other = name.split(".")[1]
            assert other in LAYERS, f"{rel} imports {name}, outside the listed layers"
            if LAYERS.index(other) > LAYERS.index(own):
                upward.append(f"{rel} imports {name}")
    assert upward == []
    assert seen == set(LAYERS)  # the list names real layers only


def test_the_check_sees_an_upward_import(tmp_path: Path) -> None:
    bad = tmp_path / "m.py"
    bad.write_text("def f():\n    from raven_gym.results import table3\n")
    assert _imports(bad) == {"raven_gym.results"}
