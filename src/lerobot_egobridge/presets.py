"""Train and env presets shipped with the package (``configs/`` of the repository is a link to them).

They are package data, so ``lerobot-egobridge demo``, the studies and users of a wheel install
find them without a checkout: ``preset_path("egobridge_tiny")`` is what to pass to
``lerobot-train --config_path``.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from lerobot_egobridge.errors import EgoBridgeError

KINDS = ("policy", "env")


def _root() -> Path:
    return Path(str(resources.files("lerobot_egobridge") / "configs"))


def list_presets() -> dict[str, list[Path]]:
    """Preset files by kind (``policy``: train presets for --config_path, ``env``: eval env presets)."""
    return {kind: sorted((_root() / kind).glob("*.json")) for kind in KINDS}


def preset_path(name: str, kind: str = "policy") -> Path:
    """The file of preset ``name`` (with or without ``.json``)."""
    path = _root() / kind / f"{name.removesuffix('.json')}.json"
    if not path.is_file():
        known = ", ".join(p.stem for p in list_presets()[kind])
        raise EgoBridgeError(f"{path}: no {kind} preset named {name!r} (known: {known})")
    return path
