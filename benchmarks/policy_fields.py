"""``FIELD=JSON`` command-line items that change egobridge policy config fields, checked before a long run."""

from __future__ import annotations

import json
from dataclasses import fields


def parse_policy_fields(items: list[str], flag: str) -> dict:
    """``["n_action_steps=1", ...]`` -> ``{"n_action_steps": 1, ...}`` (sorted by field); a ValueError names the
    flag and the bad item, so a typo stops the script before an hour of training, not after it."""
    from lerobot_egobridge.policy.configuration_egobridge import EgoBridgeConfig

    changes = {}
    for item in items:
        name, sep, value = item.partition("=")
        malformed = ValueError(f"{flag} takes FIELD=JSON (e.g. n_action_steps=1), got {item!r}")
        if not sep:
            raise malformed
        try:
            changes[name] = json.loads(value)
        except ValueError:
            raise malformed from None
    unknown = set(changes) - {f.name for f in fields(EgoBridgeConfig)}
    if unknown:
        raise ValueError(f"{flag}: {', '.join(sorted(unknown))} is not an egobridge policy field")
    return dict(sorted(changes.items()))
