"""Push-T with the paper's embodiment and scene variants, built on gym-pusht.

``EgoBridgePushTEnv`` subclasses gym-pusht's ``PushTEnv`` and only overrides its
builders (pusher, tee, drawing), so physics, the coverage reward and the success test
stay the standard benchmark's. ``pusher="circle", background="white",
t_shape="original"`` is gym-pusht itself, step for step.

Variants (paper "Sim PushT"):

- ``pusher="triangle"``: the "robot". A salmon equilateral triangle of about the
  circle's area, and floor friction on the block multiplied by 0.7 ("lower floor
  friction"). gym-pusht's block has no Coulomb floor friction; it loses a fraction of
  its velocity every physics step through pymunk's space damping (``damping=0``, the
  default, removes all of it: the block stops when the push stops). We take that
  fraction as the floor friction ``mu = 1 - damping**dt`` and scale it, so the
  triangle's block keeps 30% of its velocity per 10 ms step and slides a little after
  each push. (A multiplier on the pusher's contact friction would be a no-op: pymunk
  multiplies the shapes' ``friction``, and gym-pusht's shapes keep the default 0; its
  ``body.friction = 1`` is never read by pymunk.)
- ``background="purple"``: the scene drawn on a purple floor instead of white.
- ``t_shape="mirrored"``: the block is the mirror image of gym-pusht's T across its bar
  (local y -> -y, so the stem points the other way), with the same mass properties;
  the goal is drawn and scored with the block's own shapes, so the goal region is the
  mirror image of the original goal too and slotting in needs a different motion.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
import pygame
import pymunk
import pymunk.pygame_util
from gym_pusht.envs.pusht import PushTEnv
from gym_pusht.envs.pymunk_override import DrawOptions

PUSHERS = ("circle", "triangle")
BACKGROUNDS: dict[str, tuple[int, int, int]] = {"white": (255, 255, 255), "purple": (147, 112, 219)}
T_SHAPES = ("original", "mirrored")

TRIANGLE_FRICTION_MULTIPLIER = 0.7
# Circumradius giving about the area of gym-pusht's radius-15 circle (687 vs 707 px^2).
TRIANGLE_CIRCUMRADIUS = 23.0
CIRCLE_COLOR = "RoyalBlue"  # gym-pusht's own pusher colour
TRIANGLE_COLOR = "Salmon"


def triangle_vertices(circumradius: float = TRIANGLE_CIRCUMRADIUS) -> list[tuple[float, float]]:
    """Vertices of the upright equilateral triangle pusher, centred on its body origin."""
    angles = (-math.pi / 2, math.pi / 6, 5 * math.pi / 6)
    return [(circumradius * math.cos(a), circumradius * math.sin(a)) for a in angles]


def tee_vertices(scale: float = 30, mirrored: bool = False) -> tuple[list, list]:
    """Gym-pusht's two T rectangles (bar, stem) in the block frame; mirrored flips y."""
    length = 4
    bar = [(-length * scale / 2, scale), (length * scale / 2, scale), (length * scale / 2, 0), (-length * scale / 2, 0)]
    stem = [(-scale / 2, scale), (-scale / 2, length * scale), (scale / 2, length * scale), (scale / 2, scale)]
    if mirrored:
        bar = [(x, -y) for x, y in bar]
        stem = [(x, -y) for x, y in stem]
    return bar, stem


def scaled_damping(damping: float | None, multiplier: float, dt: float) -> float | None:
    """Space damping whose per-step velocity loss (the floor friction) is ``multiplier`` times the base one."""
    base = 0.0 if damping is None else float(damping)
    if multiplier == 1.0:
        return damping
    mu = 1.0 - base**dt
    kept_per_step = 1.0 - multiplier * mu
    if not 0.0 <= kept_per_step <= 1.0:
        raise ValueError(f"friction multiplier {multiplier} gives a per-step velocity factor {kept_per_step} outside [0, 1]")
    return kept_per_step ** (1.0 / dt)


class EgoBridgePushTEnv(PushTEnv):
    """gym-pusht's PushTEnv with a choice of pusher, floor colour and T handedness."""

    def __init__(
        self,
        pusher: str = "circle",
        background: str = "white",
        t_shape: str = "original",
        friction_multiplier: float | None = None,
        **kwargs,
    ) -> None:
        if pusher not in PUSHERS:
            raise ValueError(f"pusher must be one of {PUSHERS}, got {pusher!r}")
        if background not in BACKGROUNDS:
            raise ValueError(f"background must be one of {tuple(BACKGROUNDS)}, got {background!r}")
        if t_shape not in T_SHAPES:
            raise ValueError(f"t_shape must be one of {T_SHAPES}, got {t_shape!r}")
        self.pusher = pusher
        self.background = background
        self.t_shape = t_shape
        if friction_multiplier is None:
            friction_multiplier = TRIANGLE_FRICTION_MULTIPLIER if pusher == "triangle" else 1.0
        self.friction_multiplier = float(friction_multiplier)
        super().__init__(**kwargs)
        self.damping = scaled_damping(self.damping, self.friction_multiplier, self.dt)

    @property
    def task_description(self) -> str:
        """Variant name, read by lerobot-eval as the episode's task string (the demos' task too)."""
        return f"{self.pusher}/{self.background}/{self.t_shape}"

    @property
    def task(self) -> str:
        """Same as ``task_description``; lerobot-eval warns unless both exist."""
        return self.task_description

    def add_circle(self, space: pymunk.Space, position, radius: float) -> pymunk.Body:
        """Build the pusher: gym-pusht's circle, or the triangle (kinematic, never rotates)."""
        if self.pusher == "circle":
            return PushTEnv.add_circle(space, position, radius)
        body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        body.position = position
        shape = pymunk.Poly(body, triangle_vertices())
        shape.color = pygame.Color(TRIANGLE_COLOR)
        space.add(body, shape)
        return body

    def add_tee(self, space: pymunk.Space, position, angle: float, scale: float = 30, color: str = "LightSlateGray", mask=None):
        """Build the block: gym-pusht's T, or its mirror image with the same mass properties."""
        if self.t_shape == "original":
            return PushTEnv.add_tee(space, position, angle, scale=scale, color=color, mask=mask)
        if mask is None:
            mask = pymunk.ShapeFilter.ALL_MASKS()
        mass = 1
        bar, stem = tee_vertices(scale, mirrored=True)
        # gym-pusht sums the bar's moment twice; keep it so both Ts have the same dynamics.
        inertia = 2 * pymunk.moment_for_poly(mass, vertices=bar)
        body = pymunk.Body(mass, inertia)
        shapes = [pymunk.Poly(body, bar), pymunk.Poly(body, stem)]
        for shape in shapes:
            shape.color = pygame.Color(color)
            shape.filter = pymunk.ShapeFilter(mask=mask)
        body.center_of_gravity = (shapes[0].center_of_gravity + shapes[1].center_of_gravity) / 2
        body.angle = angle
        body.position = position
        space.add(body, *shapes)
        return body, shapes

    def _draw(self) -> pygame.Surface:
        """gym-pusht's drawing (goal, then bodies) on this variant's floor colour."""
        screen = pygame.Surface((512, 512))
        screen.fill(BACKGROUNDS[self.background])
        draw_options = DrawOptions(screen)
        goal_body = self.get_goal_pose_body(self.goal_pose)
        for shape in self.block.shapes:
            points = [goal_body.local_to_world(v) for v in shape.get_vertices()]
            points = [pymunk.pygame_util.to_pygame(p, draw_options.surface) for p in points]
            points += [points[0]]
            pygame.draw.polygon(screen, pygame.Color("LightGreen"), points)
        self.space.debug_draw(draw_options)
        return screen

    def _get_img(self, screen: pygame.Surface, width: int, height: int, render_action: bool = False) -> np.ndarray:
        """gym-pusht's frame, read from the surface in one contiguous copy: its copy of the transposed
        ``pixels3d`` view costs about 3x as much, and every observation of a rollout pays it."""
        if render_action:  # the visualisation, with its action marker
            return super()._get_img(screen, width, height, render_action)
        rows = np.frombuffer(pygame.image.tobytes(screen, "RGB"), np.uint8)
        return cv2.resize(rows.reshape(screen.get_height(), screen.get_width(), 3), (width, height))

    def block_keypoints(self) -> np.ndarray:
        """(8, 2) world coordinates of the block's rectangle corners (gym-pusht's keypoint order)."""
        return self.get_keypoints(self._block_shapes)

    def goal_keypoints(self) -> np.ndarray:
        """(8, 2) world coordinates of the goal region's corners, in the block's keypoint order."""
        goal_body = self.get_goal_pose_body(self.goal_pose)
        return np.array([goal_body.local_to_world(v) for s in self._block_shapes for v in s.get_vertices()])
