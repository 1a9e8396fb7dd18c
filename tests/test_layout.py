"""The house rules of the package layout (docs/design.md, "Layout"), checked on the source itself."""

from __future__ import annotations

import ast
from collections import defaultdict
from pathlib import Path

from conftest import REPO

PKG = REPO / "src" / "lerobot_egobridge"


def _module_name(path: Path) -> str:
    parts = path.relative_to(PKG.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {_module_name(p): p for p in PKG.rglob("*.py")}


def _imports(path: Path, top_level_only: bool) -> set[str]:
    """Plugin modules that ``path`` imports (a from-import of a submodule counts as that module)."""
    tree = ast.parse(path.read_text())
    nodes = tree.body if top_level_only else list(ast.walk(tree))
    found = set()
    for node in nodes:
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.startswith("lerobot_egobridge")}
        elif isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("lerobot_egobridge"):
            for alias in node.names:
                sub = f"{node.module}.{alias.name}"
                found.add(sub if sub in MODULES else node.module)
    return found


def test_nothing_outside_cli_imports_the_cli():
    offenders = {
        name: sorted(i for i in _imports(path, top_level_only=False) if i.split(".")[:2] == ["lerobot_egobridge", "cli"])
        for name, path in MODULES.items()
        if not name.startswith("lerobot_egobridge.cli")
    }
    assert {k: v for k, v in offenders.items() if v} == {}


def test_module_level_imports_have_no_cycles():
    graph = {name: _imports(path, top_level_only=True) for name, path in MODULES.items()}
    # An import of a.b.c also runs a/__init__ and a.b/__init__; parent packages are not arrows here.
    graph = {m: {i for i in deps if i in MODULES and not m.startswith(i + ".") and i != m} for m, deps in graph.items()}
    state: dict[str, int] = defaultdict(int)  # 0 new, 1 on the stack, 2 done
    cycles = []

    def visit(node: str, stack: list[str]) -> None:
        state[node] = 1
        for nxt in sorted(graph[node]):
            if state[nxt] == 1:
                cycles.append(stack[stack.index(nxt):] + [nxt])
            elif state[nxt] == 0:
                visit(nxt, [*stack, nxt])
        state[node] = 2

    for name in sorted(graph):
        if state[name] == 0:
            visit(name, [name])
    assert cycles == []


def test_one_module_creates_lerobot_datasets():
    creators = [name for name, path in MODULES.items() if "LeRobotDataset.create(" in path.read_text()]
    assert creators == ["lerobot_egobridge.datasets.writer"]


def test_no_folder_holds_more_than_12_modules():
    sizes = {str(d.relative_to(PKG.parent)): len(list(d.glob("*.py"))) for d in [PKG, *PKG.rglob("*")] if d.is_dir()}
    assert {d: n for d, n in sizes.items() if n > 12} == {}


def test_the_policy_does_not_branch_on_its_backbone():
    tree = ast.parse((PKG / "policy" / "modeling_egobridge.py").read_text())
    tests = [ast.unparse(n.test) for n in ast.walk(tree) if isinstance(n, (ast.If, ast.IfExp))]
    assert [t for t in tests if "backbone" in t or "Diffusion" in t or "Transformer" in t or "isinstance" in t] == []


GROUND = ("errors", "alignment", "datasets", "evaluation", "presets", "video_backend")
DOMAINS = ("aria", "viperx", "pusht", "cotrain", "policy", "analysis")


def test_arrows_run_from_the_cli_down_to_the_ground_never_back():
    def area(module: str) -> str:
        return module.split(".")[1] if "." in module else ""

    back = {
        name: sorted(i for i in _imports(path, top_level_only=False) if area(i) in (*DOMAINS, "cli"))
        for name, path in MODULES.items()
        if area(name) in GROUND
    }
    assert {k: v for k, v in back.items() if v} == {}


def test_backbone_names_and_diffusion_fields_are_defined_once_and_match_lerobot():
    from dataclasses import fields

    from lerobot.policies.diffusion.configuration_diffusion import DiffusionConfig

    from lerobot_egobridge.policy.configuration_egobridge import BACKBONES, DIFFUSION_FIELDS, EgoBridgeConfig
    from lerobot_egobridge.policy.modeling_egobridge import BACKBONE_CLASSES

    assert tuple(BACKBONE_CLASSES) == BACKBONES
    ours, lerobots = {f.name for f in fields(EgoBridgeConfig)}, {f.name for f in fields(DiffusionConfig)}
    assert set(DIFFUSION_FIELDS) <= ours & lerobots
