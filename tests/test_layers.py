"""The layering of docs/architecture.md: every import goes down the chain, never up or across.

Each package (or top-level module) of ``uavpatrol`` sits in one layer; a module may import
from its own package and from packages of lower layers only. Imports inside functions count
too. Packages of one layer do not import each other, so there is no cycle.
"""

import ast
from pathlib import Path

import uavpatrol

LAYERS = (
    ("errors",),
    ("fileio", "video", "geometry", "messages"),
    ("link", "data"),
    ("sim", "labeling"),
    ("models",),
    ("training", "control"),
    ("evaluation", "policy"),
    ("runtime",),
    ("patrol",),
    ("station",),
    ("workflow", "bench"),
    ("cli",),
)
LAYER = {name: rank for rank, names in enumerate(LAYERS) for name in names}
SOURCE = Path(uavpatrol.__file__).parent


def imported_packages(path: Path):
    """(line, package) of every ``uavpatrol.PACKAGE`` a source file imports."""
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.module == "uavpatrol":
            yield from ((node.lineno, alias.name) for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("uavpatrol."):
            yield node.lineno, node.module.split(".")[1]
        elif isinstance(node, ast.Import):
            yield from ((node.lineno, a.name.split(".")[1]) for a in node.names if a.name.startswith("uavpatrol."))


def package_of(path: Path) -> str:
    return path.relative_to(SOURCE).with_suffix("").parts[0]


def test_every_package_has_a_layer():
    packages = {package_of(p) for p in SOURCE.rglob("*.py")} - {"__init__"}
    assert packages <= set(LAYER), f"packages without a layer: {sorted(packages - set(LAYER))}"


def test_no_import_reaches_up_or_across_the_layers():
    wrong = []
    for path in sorted(SOURCE.rglob("*.py")):
        package = package_of(path)
        if package == "__init__":
            continue
        for line, target in imported_packages(path):
            if target != package and LAYER[target] >= LAYER[package]:
                wrong.append(f"{path.relative_to(SOURCE)}:{line} imports {target} "
                             f"(layer {LAYER[target]}) from {package} (layer {LAYER[package]})")
    assert not wrong, "\n".join(wrong)


def test_the_checker_sees_an_upward_import(tmp_path):
    """The rule is not vacuous: a link module importing the runtime is caught."""
    source = tmp_path / "bad.py"
    source.write_text("def f():\n    from uavpatrol.runtime.loop import RuntimeLoop\n")
    assert list(imported_packages(source)) == [(2, "runtime")]
    assert LAYER["runtime"] > LAYER["link"]
