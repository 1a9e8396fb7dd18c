"""A wheel install, with no checkout on the path, runs `lerobot-egobridge demo` (presets ship as package data)."""

from __future__ import annotations

import os
import site
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import REPO

pytestmark = pytest.mark.slow


def _run(cmd: list[str], cwd: Path, env: dict | None = None) -> subprocess.CompletedProcess:
    result = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=600, env=env)
    assert result.returncode == 0, f"{cmd}\n{result.stdout[-2000:]}\n{result.stderr[-4000:]}"
    return result


def test_wheel_install_runs_the_demo_from_outside_the_checkout(tmp_path):
    dist = tmp_path / "dist"
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(dist), str(REPO)],
         cwd=tmp_path)  # fmt: skip
    wheel = next(dist.glob("lerobot_policy_egobridge-*.whl"))

    # A fresh venv that sees this environment's dependencies (LeRobot, torch, ...) as a plain path
    # entry: their .pth files, the editable install of the checkout among them, are not processed.
    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", "--without-pip", str(venv)], cwd=tmp_path)
    py = venv / "bin" / "python"
    purelib = Path(_run([str(py), "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"], cwd=tmp_path)
                   .stdout.strip())  # fmt: skip
    (purelib / "_deps.pth").write_text("\n".join(site.getsitepackages()) + "\n")
    _run([sys.executable, "-m", "pip", "--python", str(py), "install", "--no-deps", "--no-index", "-q", str(wheel)],
         cwd=tmp_path)  # fmt: skip
    # lerobot-train as pip would have written it for the venv (the demo runs it beside its python).
    (venv / "bin" / "lerobot-train").write_text(
        f"#!{py}\nimport sys\nfrom lerobot.scripts.lerobot_train import main\nsys.exit(main())\n"
    )
    (venv / "bin" / "lerobot-train").chmod(0o755)

    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["HF_HUB_OFFLINE"] = "1"
    where = _run([str(py), "-c", "import lerobot_egobridge, lerobot_egobridge.presets as p; "
                  "print(lerobot_egobridge.__file__); print(p.preset_path('egobridge_tiny'))"], cwd=tmp_path, env=env)
    module_file, preset = where.stdout.split()
    assert module_file.startswith(str(purelib)) and preset.startswith(str(purelib)), where.stdout
    assert str(REPO) not in where.stdout

    demo = _run([str(venv / "bin" / "lerobot-egobridge"), "demo", "--steps", "2", "--out", str(tmp_path / "demo")],
                cwd=tmp_path, env=env)  # fmt: skip
    assert "| 2 |" in demo.stdout and (tmp_path / "demo/train/checkpoints/last/pretrained_model/config.json").is_file()
