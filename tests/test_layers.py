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


# The light runtime: PyTorch, ONNX and TensorBoard come with the training extra only
# (pyproject's `train`), so only the modules that train or build networks may load them.
TRAINING_LIBRARIES = ("torch", "onnx", "tensorboard")
LOADS_TRAINING_LIBRARIES = (
    "uavpatrol.training",
    "uavpatrol.data.batches",
    "uavpatrol.models.blocks", "uavpatrol.models.checkpoint", "uavpatrol.models.dronet",
    "uavpatrol.models.mixture_loss", "uavpatrol.models.onnx_export", "uavpatrol.models.registry",
    "uavpatrol.models.resnet6", "uavpatrol.models.trailnet", "uavpatrol.models.uavpatrolnet",
)
"""Modules (or packages) that may import a training library as they are imported."""


def module_name(path: Path) -> str:
    parts = path.relative_to(SOURCE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def import_time_imports(path: Path) -> set[str]:
    """Every module name a source file imports as it is imported (module level, inside
    ``if``/``try`` too; not inside functions or classes), ``from A import B`` as A and A.B."""
    names = set()

    def visit(body):
        for node in body:
            if isinstance(node, ast.Import):
                names.update(a.name for a in node.names)
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names.add(node.module)
                names.update(f"{node.module}.{a.name}" for a in node.names)
            elif isinstance(node, (ast.If, ast.Try)):
                for block in (node.body, node.orelse, getattr(node, "finalbody", []),
                              *(h.body for h in getattr(node, "handlers", []))):
                    visit(block)

    visit(ast.parse(path.read_text(encoding="utf-8")).body)
    return names


def training_library_chains(sources: dict[str, Path]) -> dict[str, list[str]]:
    """Module -> the import chain by which importing it loads a training library (only the
    modules that do)."""
    direct = {name: import_time_imports(path) for name, path in sources.items()}
    chains: dict[str, list[str] | None] = {}

    def chain(name: str) -> list[str] | None:
        if name not in chains:
            chains[name] = None  # a cycle is no chain
            for imported in sorted(direct[name]):
                if imported.split(".")[0] in TRAINING_LIBRARIES:
                    chains[name] = [name, imported]
                    break
                parts = imported.split(".")
                inner = next((c for k in range(len(parts), 0, -1)
                              if ".".join(parts[:k]) in sources and ".".join(parts[:k]) != name
                              and (c := chain(".".join(parts[:k])))), None)
                if inner:
                    chains[name] = [name, *inner]
                    break
        return chains[name]

    return {name: c for name in sources if (c := chain(name))}


def allowed_to_load_training_libraries(name: str) -> bool:
    return any(name == m or name.startswith(m + ".") for m in LOADS_TRAINING_LIBRARIES)


def test_only_training_modules_load_torch_onnx_or_tensorboard_when_imported():
    """The runtime (predictor, policy, runtime, station, sim, labeling, link, cli ...) imports
    torch lazily, if at all, so that it runs from a plain `pip install uavpatrol`."""
    sources = {module_name(p): p for p in SOURCE.rglob("*.py")}
    chains = training_library_chains(sources)
    wrong = [" -> ".join(c) for name, c in sorted(chains.items()) if not allowed_to_load_training_libraries(name)]
    assert not wrong, "\n".join(wrong)
    assert "uavpatrol.models.registry" in chains and "uavpatrol.models.predictor" not in chains


def test_the_training_library_checker_follows_imports(tmp_path):
    """A module importing a network module at its top loads torch through it; a lazy import does not."""
    (tmp_path / "net.py").write_text("from torch import nn\n")
    (tmp_path / "eager.py").write_text("import numpy\nfrom pkg.net import Net\n")
    (tmp_path / "lazy.py").write_text("def load():\n    from pkg.net import Net\n")
    (tmp_path / "guarded.py").write_text("try:\n    import tensorboard\nexcept ImportError:\n    pass\n")
    sources = {f"pkg.{p.stem}": p for p in tmp_path.glob("*.py")}
    assert training_library_chains(sources) == {"pkg.net": ["pkg.net", "torch"],
                                                "pkg.eager": ["pkg.eager", "pkg.net", "torch"],
                                                "pkg.guarded": ["pkg.guarded", "tensorboard"]}
