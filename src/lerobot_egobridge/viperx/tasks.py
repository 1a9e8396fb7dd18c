"""Tasks on the ViperX rig: where objects and target pads go, how episodes are drawn and
when they succeed. World frame as in viperx_scene (X forward, Y left, Z up).

- ``quadrants``: one cube near the table centre, four pads (0 far-left, 1 far-right,
  2 near-left, 3 near-right); the episode's target pad is green, the others grey. Put the
  cube on the green pad. The quadrant set is restrictable per embodiment, so robot demos
  can leave out a quadrant that only human demos show (behaviour generalisation).
- ``relay``: the cube starts far on the left, where only the left arm reaches, and must
  end on the green pad far on the right, where only the right arm reaches: the left arm
  sets it down in the yellow handover zone in the middle and the right arm takes it on.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lerobot_egobridge.viperx.scene import TABLE_Z

CUBE_HALF = 0.02
PAD_HALF = 0.05
QUADRANT_CENTERS = np.array([[0.55, 0.17], [0.55, -0.17], [0.35, 0.17], [0.35, -0.17]])
RELAY_START = np.array([0.45, 0.47])
RELAY_HANDOVER = np.array([0.45, 0.0])
RELAY_GOAL = np.array([0.45, -0.47])
_TARGET_RGBA = "0.2 0.75 0.25 1"
_OTHER_RGBA = "0.55 0.58 0.65 1"
_HANDOVER_RGBA = "0.9 0.8 0.2 1"


def _pad(name: str, xy: np.ndarray, rgba: str) -> str:
    return (
        f'<geom name="{name}" type="box" pos="{xy[0]} {xy[1]} {TABLE_Z + 0.001}" '
        f'size="{PAD_HALF} {PAD_HALF} 0.001" rgba="{rgba}" contype="0" conaffinity="0"/>'
    )


def _cube(xy: np.ndarray) -> str:
    return (
        f'<body name="cube" pos="{xy[0]} {xy[1]} {TABLE_Z + CUBE_HALF}"><freejoint name="cube"/>'
        f'<geom name="cube" type="box" size="{CUBE_HALF} {CUBE_HALF} {CUBE_HALF}" mass="0.05" '
        'rgba="0.85 0.15 0.12 1" condim="4" friction="1 0.005 0.0001" solimp="2 1 0.01" solref="0.01 1"/></body>'
    )


@dataclass(frozen=True)
class Episode:
    """One drawn episode: cube start (xy), target pad centre (xy) and, for quadrants, its index."""

    cube_xy: np.ndarray
    goal_xy: np.ndarray
    quadrant: int = -1


class QuadrantTask:
    """Pick the cube near the table centre and place it on the episode's target quadrant pad."""

    name = "quadrants"
    episode_length = 300

    def __init__(self, quadrants: tuple[int, ...] = (0, 1, 2, 3)) -> None:
        if not quadrants or any(q not in range(4) for q in quadrants):
            raise ValueError(f"quadrants must be a non-empty subset of 0..3, got {quadrants}")
        self.quadrants = tuple(sorted(set(quadrants)))

    def xml(self) -> str:
        pads = "".join(_pad(f"pad_{k}", QUADRANT_CENTERS[k], _OTHER_RGBA) for k in range(4))
        return pads + _cube(np.array([0.45, 0.0]))

    def sample(self, rng: np.random.Generator, quadrant: int | None = None) -> Episode:
        if quadrant is None:
            quadrant = int(rng.choice(self.quadrants))
        elif quadrant not in range(4):
            raise ValueError(f"quadrant must be in 0..3, got {quadrant}")
        cube = np.array([0.45, 0.0]) + rng.uniform(-0.03, 0.03, size=2)
        return Episode(cube_xy=cube, goal_xy=QUADRANT_CENTERS[quadrant].copy(), quadrant=quadrant)

    def pad_colors(self, episode: Episode) -> dict[str, str]:
        return {f"pad_{k}": _TARGET_RGBA if k == episode.quadrant else _OTHER_RGBA for k in range(4)}


class RelayTask:
    """Carry the cube from the far left to the far right pad: a handover across both arms."""

    name = "relay"
    episode_length = 600

    def xml(self) -> str:
        return (
            _pad("pad_start", RELAY_START, _OTHER_RGBA)
            + _pad("pad_handover", RELAY_HANDOVER, _HANDOVER_RGBA)
            + _pad("pad_goal", RELAY_GOAL, _TARGET_RGBA)
            + _cube(RELAY_START)
        )

    def sample(self, rng: np.random.Generator, quadrant: int | None = None) -> Episode:
        if quadrant is not None:
            raise ValueError("the relay task has no quadrants")
        cube = RELAY_START + rng.uniform(-0.02, 0.02, size=2)
        return Episode(cube_xy=cube, goal_xy=RELAY_GOAL.copy())

    def pad_colors(self, episode: Episode) -> dict[str, str]:
        return {}


def cube_on_pad(cube_pos: np.ndarray, goal_xy: np.ndarray) -> bool:
    """The cube rests on the table (not held above it) with its centre inside the pad."""
    inside = bool(np.all(np.abs(cube_pos[:2] - goal_xy) <= PAD_HALF))
    resting = abs(cube_pos[2] - (TABLE_Z + CUBE_HALF)) < 0.01
    return inside and resting


def make_task(name: str, quadrants: tuple[int, ...] = (0, 1, 2, 3)) -> QuadrantTask | RelayTask:
    if name == "quadrants":
        return QuadrantTask(quadrants)
    if name == "relay":
        return RelayTask()
    raise ValueError(f"unknown viperx task {name!r}; expected 'quadrants' or 'relay'")
