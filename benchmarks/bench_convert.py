"""Conversion throughput (frames/s) of convert-aria and convert-viperx on synthetic inputs,
plus the VRS decode + undistort stage on the real sample (if present).

    .venv/bin/python benchmarks/bench_convert.py [--aria-frames 300] [--viperx-episodes 2]

Times cover the conversion call only (not Python start-up / imports).
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import time
from pathlib import Path

from lerobot_egobridge import cli

SHARED_VRS = Path(__file__).resolve().parents[2] / "shared" / "data" / "aria_samples" / "recording.vrs"


def _timed(argv: list[str]) -> float:
    start = time.perf_counter()
    assert cli.main(argv) == 0
    return time.perf_counter() - start


def bench_aria(tmp: Path, n_frames: int, sessions: int, workers: int) -> None:
    from lerobot_egobridge.aria.sample import AriaSampleSpec, write_aria_sample

    args = []
    for i in range(sessions):
        session = tmp / f"aria_{n_frames}_{i}"
        if not session.exists():
            write_aria_sample(session, AriaSampleSpec(n_frames=n_frames, seed=i))
        args += ["--session", str(session)]
    out = tmp / f"aria_w{workers}"
    wall = _timed(
        [
            "convert-aria",
            *args,
            "--out",
            str(out),
            "--repo-id",
            "bench/aria",
            "--hands",
            "both",
            "--workers",
            str(workers),
        ]
    )
    frames = sessions * n_frames
    print(
        f"| convert-aria (mp4 input, 480x640, both hands) | {sessions} x {n_frames} | {workers} | {wall:.1f} s | {frames / wall:.1f} |"
    )


def bench_viperx(tmp: Path, episodes: int, workers: int) -> None:
    from lerobot_egobridge.viperx.recordings.sample import write_viperx_samples

    root = tmp / "vx"
    if not root.exists():
        write_viperx_samples(root, episodes)
    for fmt in ("mcap", "hdf5"):
        out = tmp / f"vx_{fmt}_w{workers}"
        wall = _timed(
            [
                "convert-viperx",
                "--input",
                str(root / fmt),
                "--format",
                fmt,
                "--extrinsics",
                str(root / "extrinsics.json"),
                "--out",
                str(out),
                "--repo-id",
                "bench/vx",
                "--workers",
                str(workers),
            ]
        )
        frames = episodes * 100
        print(
            f"| convert-viperx ({fmt}, 3 cameras 480x640) | {episodes} x 100 | {workers} | {wall:.1f} s | {frames / wall:.1f} |"
        )


def bench_vrs_stage(repeats: int) -> None:
    try:
        from lerobot_egobridge.aria.vrs import VrsRgbSource
    except ImportError:
        return
    if not SHARED_VRS.is_file():
        return
    source = VrsRgbSource(SHARED_VRS, (480, 640))
    n = len(source.timestamps_ns)
    start = time.perf_counter()
    for _ in range(repeats):
        for i in range(n):
            source.read(i)
    wall = time.perf_counter() - start
    print(
        f"| VRS decode + undistort + rotate only (real 1408x1408 sample) | {repeats} x {n} | 1 | {wall:.1f} s | {repeats * n / wall:.1f} |"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--aria-frames", type=int, default=300)
    parser.add_argument("--viperx-episodes", type=int, default=2)
    args = parser.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="bench_convert_"))
    try:
        print("| what | frames | workers | wall | frames/s |\n|---|---|---|---|---|")
        bench_vrs_stage(repeats=10)
        bench_aria(tmp, args.aria_frames, 1, 1)
        bench_aria(tmp, args.aria_frames, 2, 2)
        bench_viperx(tmp, args.viperx_episodes, 1)
        bench_viperx(tmp, args.viperx_episodes, 2)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
