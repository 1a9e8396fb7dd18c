"""`push` and `convert-aria --push-to-hub` against a local Hub stand-in on 127.0.0.1."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from fixtures.hub_server import LocalHub

from lerobot_egobridge.aria.sample import AriaSampleSpec, write_aria_sample

VERBS = "('lerobot_egobridge.cli.hub', 'lerobot_egobridge.cli.aria')"
# Through cli.main, restricted to this area's verbs; a subprocess because huggingface_hub
# reads HF_ENDPOINT / HF_HUB_OFFLINE once at import.
RUN_MAIN = (
    f"import sys; from lerobot_egobridge import cli; cli.VERB_MODULES = {VERBS}; sys.exit(cli.main(sys.argv[1:]))"
)


def run_main(args: list[str], endpoint: str, home: Path) -> subprocess.CompletedProcess:
    env = {
        **os.environ,
        "HF_ENDPOINT": endpoint,
        "HF_HUB_DISABLE_XET": "1",
        "HF_HUB_OFFLINE": "0",
        "HF_HOME": str(home),
        "HF_HUB_DISABLE_TELEMETRY": "1",
        "NO_PROXY": "127.0.0.1",
    }
    env.pop("HF_TOKEN", None)
    return subprocess.run([sys.executable, "-c", RUN_MAIN, *args], capture_output=True, text=True, env=env, timeout=300)


@pytest.fixture(scope="module")
def pushed(tmp_path_factory):
    root = tmp_path_factory.mktemp("hub")
    write_aria_sample(root / "s", AriaSampleSpec(n_frames=20))
    with LocalHub() as hub:
        conv = run_main(
            [
                "convert-aria",
                "--session",
                str(root / "s"),
                "--out",
                str(root / "ds"),
                "--repo-id",
                "user/aria_push",
                "--hands",
                "right",
                "--push-to-hub",
            ],
            hub.endpoint,
            root / "home",
        )
        again = run_main(["push", str(root / "ds"), "--repo-id", "user/aria_again"], hub.endpoint, root / "home")
        yield hub.state, root / "ds", conv, again


def _local_files(root: Path) -> set[str]:
    return {p.relative_to(root).as_posix() for p in root.rglob("*") if p.is_file()}


def test_convert_push_uploads_every_dataset_file(pushed) -> None:
    state, ds, conv, _ = pushed
    assert conv.returncode == 0, conv.stderr[-3000:]
    arrived = state.files["user/aria_push"]
    assert set(arrived) == _local_files(ds) | {"README.md"}
    assert {"meta/info.json", "meta/stats.json", "data/chunk-000/file-000.parquet"} <= set(arrived)
    assert any(p.startswith("videos/observation.images.ego/") and p.endswith(".mp4") for p in arrived)
    for path in ("meta/info.json", "data/chunk-000/file-000.parquet"):  # LFS and regular paths intact
        assert arrived[path] == (ds / path).read_bytes()
    assert b"LeRobot" in arrived["README.md"]
    assert state.tags["user/aria_push"] == ["v3.0"]
    assert state.repos[0]["type"] == "dataset"


def test_push_verb_uploads_an_existing_dataset(pushed) -> None:
    state, ds, _, again = pushed
    assert again.returncode == 0, again.stderr[-3000:]
    assert set(state.files["user/aria_again"]) == _local_files(ds) | {"README.md"}
    assert not [u for u in state.unknown if "agent-harnesses" not in u], state.unknown


def test_push_rejects_a_folder_that_is_not_a_dataset(tmp_path, monkeypatch, capsys) -> None:
    from lerobot_egobridge import cli

    monkeypatch.setattr(cli, "VERB_MODULES", ("lerobot_egobridge.cli.hub",))
    assert cli.main(["push", str(tmp_path), "--repo-id", "user/x"]) == 2
    line = capsys.readouterr().err.strip().splitlines()[-1]
    assert line.endswith(f"{tmp_path}: not a LeRobotDataset folder (no meta/info.json)")
