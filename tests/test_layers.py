"""The package's layers hold: each one imports only the layers below it (docs/architecture.md)."""

import ast
from pathlib import Path

PACKAGE = Path(__file__).parents[1] / "moca_sim"
#: Bottom to top, as docs/architecture.md draws them.
LAYERS = ("catalog", "scene", "arm", "sim", "tasks", "expert", "language", "dialog", "data", "eval", "envs", "viz")


def imported_layers(path: Path) -> set[tuple[int, str]]:
    """(line, layer) of every moca_sim layer a source file imports, at any depth."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
            [node.module or ""] if isinstance(node, ast.ImportFrom) and node.level == 0 else []
        for name in names:
            parts = name.split(".")
            if parts[0] == "moca_sim" and len(parts) > 1 and parts[1] in LAYERS:
                found.add((node.lineno, parts[1]))
    return found


def test_every_layer_imports_only_the_layers_below_it():
    assert {p.name for p in PACKAGE.iterdir() if p.is_dir() and (p / "__init__.py").exists()} == set(LAYERS)
    upward = []
    for rank, layer in enumerate(LAYERS):
        for path in sorted((PACKAGE / layer).rglob("*.py")):
            for line, other in sorted(imported_layers(path)):
                if LAYERS.index(other) > rank:
                    upward.append(f"{path.relative_to(PACKAGE)}:{line} imports moca_sim.{other}")
    assert not upward, upward


def test_the_architecture_guide_draws_the_same_layers():
    guide = (PACKAGE.parent / "docs/architecture.md").read_text()
    drawn = [line.split()[0] for line in guide.split("```")[1].splitlines() if line and not line.startswith(" ")]
    assert drawn == list(reversed(LAYERS))
