"""A scripted Push-T expert that plans over push primitives on a copy of the physics.

The paper's demos were teleoperated; this expert makes ours. It reads the privileged
state (pusher and block poses) of an ``EgoBridgePushTEnv`` and repeats:

1. *choose* a push: contact points sampled on the T's outline, each pushed along the
   inward normal or at +-30 degrees to it, fast or slow, every candidate rolled out on
   a second env (same pusher, T and friction) from the current block pose; the score
   is the keypoint error it removes per control step, travel to the contact included;
2. *approach* the contact's stand-off point around the block (shortest path over the
   hull of the block grown by the pusher's size), then settle there;
3. *push*: from the exact current state, roll out the chosen push for every length
   (with two settle steps after it) and execute the best length.

Near the goal the slow candidates win, which is the fine-alignment phase. gym-pusht's
contact friction is zero, so a push acts along the contacted edge's normal; that is
why the candidates are indexed by contact point and not by pusher path alone.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass

import numpy as np
import shapely.geometry as sg

from lerobot_egobridge.pusht.env import EgoBridgePushTEnv, tee_vertices, triangle_vertices

FAST_SPEED = 14.0  # px of target motion per control step
SLOW_SPEED = 4.0
FAST_STEPS = 10
SLOW_STEPS = 6
FINE_SPEED = 1.5  # the last millimetres: only offered once the keypoint error is below FINE_BELOW
FINE_STEPS = 8
FINE_BELOW = 100.0  # px^2
TRAVEL_SPEED = 22.0
CLEARANCE = 9.0  # extra margin around the block while travelling
STANDOFF_GAP = 3.0  # gap between pusher and block at the start of a push
SETTLE_STEPS = 2
SHORTLIST = 8  # candidates re-scored with settle steps
ANGLES = (0.0, math.radians(30), -math.radians(30))
WORKSPACE = (22.0, 490.0)


def _rot(theta: float) -> np.ndarray:
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s], [s, c]])


@dataclass
class Push:
    """A push primitive: start the pusher at ``start`` and move its target along ``direction``."""

    start: np.ndarray
    direction: np.ndarray
    speed: float
    steps: int
    normal: np.ndarray  # outward normal of the contacted edge: the pusher comes in against it

    def targets(self, n: int) -> list[np.ndarray]:
        return [self.start + self.direction * self.speed * (k + 1) for k in range(n)]


class PushTExpert:
    """Closed-loop scripted expert; ``act()`` returns the next 2-d target position."""

    def __init__(self, env: EgoBridgePushTEnv) -> None:
        self.env = env
        self.sim = EgoBridgePushTEnv(
            pusher=env.pusher,
            background=env.background,
            t_shape=env.t_shape,
            friction_multiplier=env.friction_multiplier,
            obs_type="state",
        )
        self.sim.reset(seed=0)
        bar, stem = tee_vertices(mirrored=env.t_shape == "mirrored")
        self.local_keypoints = np.array(bar + stem, dtype=float)
        self.edges = self._outline_edges(env.t_shape == "mirrored")
        if env.pusher == "circle":
            self.pusher_vertices = None
            self.pusher_radius = 15.0
        else:
            self.pusher_vertices = np.array(triangle_vertices())
            self.pusher_radius = float(np.linalg.norm(self.pusher_vertices, axis=1).max())
        self.queue: list[np.ndarray] = []
        self.tabu: list[np.ndarray] = []
        self.phase = "choose"
        self.push: Push | None = None
        self.wait = 0

    # ----- geometry -------------------------------------------------------------------
    @staticmethod
    def _outline_edges(mirrored: bool) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """(a, b, outward normal) of the T's outline edges in the block frame."""
        e = [
            ((-60, 0), (60, 0), (0, -1)),
            ((60, 0), (60, 30), (1, 0)),
            ((-60, 0), (-60, 30), (-1, 0)),
            ((15, 30), (60, 30), (0, 1)),
            ((-60, 30), (-15, 30), (0, 1)),
            ((15, 30), (15, 120), (1, 0)),
            ((-15, 30), (-15, 120), (-1, 0)),
            ((-15, 120), (15, 120), (0, 1)),
        ]
        sign = -1.0 if mirrored else 1.0
        flip = np.array([1.0, sign])
        return [(np.array(a) * flip, np.array(b) * flip, np.array(n) * flip) for a, b, n in e]

    def _support(self, direction: np.ndarray) -> float:
        """Distance from the pusher's centre to its extreme point along ``direction``."""
        if self.pusher_vertices is None:
            return self.pusher_radius
        return float((self.pusher_vertices @ direction).max())

    def _pusher_geom(self, center: np.ndarray) -> sg.base.BaseGeometry:
        if self.pusher_vertices is None:
            return sg.Point(center).buffer(self.pusher_radius, 8)
        return sg.Polygon(self.pusher_vertices + center)

    def _block_geom(self, pose: np.ndarray) -> sg.base.BaseGeometry:
        bar, stem = tee_vertices(mirrored=self.env.t_shape == "mirrored")
        r, p = _rot(pose[2]), pose[:2]
        return sg.Polygon(np.array(bar) @ r.T + p).union(sg.Polygon(np.array(stem) @ r.T + p))

    def cost(self, pose: np.ndarray) -> float:
        """Mean squared distance (px^2) between the block's and the goal's keypoints."""
        goal = self.env.goal_pose
        kp = self.local_keypoints @ _rot(pose[2]).T + pose[:2]
        kg = self.local_keypoints @ _rot(goal[2]).T + goal[:2]
        return float(((kp - kg) ** 2).sum(axis=1).mean())

    def _block_pose(self) -> np.ndarray:
        b = self.env.block
        return np.array([b.position.x, b.position.y, b.angle])

    # ----- simulation on the copy ------------------------------------------------------
    def _load_sim(self, agent_pos, agent_vel, pose: np.ndarray, block_vel=(0.0, 0.0), block_omega=0.0) -> None:
        s = self.sim
        s.agent.position = tuple(agent_pos)
        s.agent.velocity = tuple(agent_vel)
        # Angle first: pymunk keeps the centre of gravity fixed when the angle is set.
        s.block.angle = float(pose[2])
        s.block.position = (float(pose[0]), float(pose[1]))
        s.block.velocity = tuple(block_vel)
        s.block.angular_velocity = float(block_omega)

    def _sim_step(self, target: np.ndarray) -> None:
        """gym-pusht's PD control and physics for one control step, without the reward."""
        s = self.sim
        tx, ty = float(target[0]), float(target[1])
        n_sub = int(1 / (s.dt * s.control_hz))
        for _ in range(n_sub):
            px, py = s.agent.position
            vx, vy = s.agent.velocity
            ax = s.k_p * (tx - px) - s.k_v * vx
            ay = s.k_p * (ty - py) - s.k_v * vy
            s.agent.velocity = (vx + ax * s.dt, vy + ay * s.dt)
            s.space.step(s.dt)

    def _sim_pose(self) -> np.ndarray:
        b = self.sim.block
        return np.array([b.position.x, b.position.y, b.angle])

    def _rollout_prefix(self, push: Push, pose: np.ndarray) -> tuple[float, int]:
        """Best keypoint cost over the push's prefixes (from rest at its start) and its length."""
        self._load_sim(push.start, (0.0, 0.0), pose)
        best, best_k = math.inf, 0
        for k, target in enumerate(push.targets(push.steps)):
            self._sim_step(target)
            c = self.cost(self._sim_pose())
            if c < best:
                best, best_k = c, k + 1
        return best, best_k

    def _rollout_exact(self, targets: list[np.ndarray]) -> float:
        """Cost after ``targets`` then settle steps, from the real env's current state."""
        e = self.env
        self._load_sim(e.agent.position, e.agent.velocity, self._block_pose(), e.block.velocity, e.block.angular_velocity)
        for target in targets:
            self._sim_step(target)
        for _ in range(SETTLE_STEPS):
            self._sim_step(targets[-1])
        return self.cost(self._sim_pose())

    # ----- planning ---------------------------------------------------------------------
    def _candidates(self, pose: np.ndarray, fine: bool) -> list[Push]:
        r, p = _rot(pose[2]), pose[:2]
        block = self._block_geom(pose)
        pushes = []
        for a, b, n in self.edges:
            n_w = r @ n
            for frac in (0.15, 0.5, 0.85):
                contact = p + r @ (a + frac * (b - a))
                start = contact + n_w * (self._support(-n_w) + STANDOFF_GAP)
                if not (WORKSPACE[0] <= start[0] <= WORKSPACE[1] and WORKSPACE[0] <= start[1] <= WORKSPACE[1]):
                    continue
                if self._pusher_geom(start).distance(block) < 1.0:
                    continue  # the pusher does not fit there (inner corner of the T)
                for ang in ANGLES:
                    d = _rot(ang) @ -n_w
                    pushes.append(Push(start, d, FAST_SPEED, FAST_STEPS, n_w))
                    pushes.append(Push(start, d, SLOW_SPEED, SLOW_STEPS, n_w))
                    if fine:
                        pushes.append(Push(start, d, FINE_SPEED, FINE_STEPS, n_w))
        return pushes

    def _obstacle(self, pose: np.ndarray) -> sg.base.BaseGeometry:
        return self._block_geom(pose).buffer(self.pusher_radius + CLEARANCE, 2)

    def _path(self, start: np.ndarray, goal: np.ndarray, pose: np.ndarray) -> list[np.ndarray] | None:
        """Waypoints from ``start`` to ``goal`` around the grown block (visibility graph on its hull).

        None when the goal cannot be reached without touching the block (e.g. a gap to the wall
        narrower than the pusher).
        """
        obstacle = self._obstacle(pose)
        inner = obstacle.buffer(-1.0)
        prefix: list[np.ndarray] = []
        if inner.contains(sg.Point(start)):
            # Leave the grown block first, straight out from the nearest boundary point.
            exit_pt = np.array(obstacle.exterior.interpolate(obstacle.exterior.project(sg.Point(start))).coords[0])
            out = exit_pt - pose[:2]
            exit_pt = exit_pt + 2.0 * out / (np.linalg.norm(out) + 1e-9)
            prefix = [exit_pt]
            start = exit_pt
        hull = np.array(obstacle.convex_hull.exterior.coords[:-1])
        centre = hull.mean(axis=0)
        hull = centre + (hull - centre) * 1.04
        hull = np.clip(hull, WORKSPACE[0], WORKSPACE[1])
        nodes = [start, *hull, goal]

        # The goal (an entry point) may sit in an inner corner of the grown block: edges into
        # it are checked by sliding the pusher's own shape along them.
        block = self._block_geom(pose)
        goal_idx = len(nodes) - 1

        def free(u: np.ndarray, v: np.ndarray, into_goal: bool) -> bool:
            if not into_goal:
                return not inner.intersects(sg.LineString([u, v]))
            n = max(2, int(np.linalg.norm(v - u) / 4.0) + 1)
            return all(self._pusher_geom(u + (v - u) * t).distance(block) > 1.0 for t in np.linspace(0, 1, n))

        dist = {0: 0.0}
        prev: dict[int, int] = {}
        heap = [(0.0, 0)]
        done: set[int] = set()
        while heap:
            d, i = heapq.heappop(heap)
            if i in done:
                continue
            done.add(i)
            if i == goal_idx:
                break
            for j in range(len(nodes)):
                if j in done:
                    continue
                if not free(nodes[i], nodes[j], j == goal_idx):
                    continue
                nd = d + float(np.linalg.norm(nodes[i] - nodes[j]))
                if nd < dist.get(j, math.inf):
                    dist[j] = nd
                    prev[j] = i
                    heapq.heappush(heap, (nd, j))
        if goal_idx not in prev:
            return None
        chain = [goal_idx]
        while chain[-1] != 0:
            chain.append(prev[chain[-1]])
        return [*prefix, *(nodes[i] for i in reversed(chain[:-1]))]

    @staticmethod
    def _densify(points: list[np.ndarray], start: np.ndarray, speed: float) -> list[np.ndarray]:
        out = []
        cur = start
        for p in points:
            seg = p - cur
            n = max(1, int(math.ceil(np.linalg.norm(seg) / speed)))
            out.extend(cur + seg * (k + 1) / n for k in range(n))
            cur = p
        return out

    def _rollout_settled(self, push: Push, pose: np.ndarray) -> tuple[float, int]:
        """Like ``_rollout_prefix`` but each length is followed by the settle steps, as executed."""
        best, best_k = math.inf, 0
        for k in range(1, push.steps + 1):
            self._load_sim(push.start, (0.0, 0.0), pose)
            targets = push.targets(k)
            for target in targets + [targets[-1]] * SETTLE_STEPS:
                self._sim_step(target)
            c = self.cost(self._sim_pose())
            if c < best:
                best, best_k = c, k
        return best, best_k

    def _choose(self) -> None:
        pose = self._block_pose()
        agent = np.array(self.env.agent.position)
        now = self.cost(pose)
        min_gain = max(0.2, 0.01 * now)
        # Screen every candidate by its prefixes (one rollout each), then re-score the most
        # promising ones with the settle steps they will be executed with.
        screened = []
        for push in self._candidates(pose, fine=now < FINE_BELOW):
            if any(np.linalg.norm(push.start - t) < 4.0 for t in self.tabu):
                continue
            after, k = self._rollout_prefix(push, pose)
            if now - after < min_gain:
                continue
            travel = float(np.linalg.norm(push.start - agent)) / TRAVEL_SPEED
            screened.append(((now - after) / (travel + k + 3.0), travel, push))
        screened.sort(key=lambda item: -item[0])
        best_score, best = -math.inf, None
        for _, travel, push in screened[:SHORTLIST]:
            after, k = self._rollout_settled(push, pose)
            gain = now - after
            if gain < min_gain:
                continue
            score = gain / (travel + k + SETTLE_STEPS + 3.0)
            if score > best_score:
                best_score, best = score, push
        if best is None:
            # Nothing helps from here: back off and try again from a fresh position.
            self.queue = [agent + (agent - pose[:2]) / (np.linalg.norm(agent - pose[:2]) + 1e-9) * 30.0]
            self.tabu = []
            return
        entry = best.start + best.normal * (CLEARANCE + self.pusher_radius)
        path = self._path(agent, entry, pose)
        if path is None:
            self.tabu.append(best.start)  # unreachable: choose again without it
            return
        self.push = best
        self.queue = self._densify([*path, best.start], agent, TRAVEL_SPEED)
        self.phase = "arrive"
        self.wait = 0

    def _arrive(self) -> None:
        agent = np.array(self.env.agent.position)
        speed = float(np.linalg.norm(np.array(self.env.agent.velocity)))
        if (np.linalg.norm(agent - self.push.start) > 1.5 or speed > 15.0) and self.wait < 4:
            self.wait += 1
            self.queue = [self.push.start]
            return
        self.phase = "push"

    def _push(self) -> None:
        push = self.push
        now = self.cost(self._block_pose())
        start = np.array(self.env.agent.position)
        base = Push(start, push.direction, push.speed, push.steps, push.normal)
        best, best_n = now, 0
        for n in range(1, push.steps + 1):
            c = self._rollout_exact(base.targets(n))
            if c < best:
                best, best_n = c, n
        self.phase = "choose"
        if best_n == 0:
            self.tabu.append(push.start)  # the prediction from rest did not hold here
            return
        self.tabu = []
        targets = base.targets(best_n)
        self.queue = targets + [targets[-1]] * SETTLE_STEPS

    def reset(self) -> None:
        """Forget the current plan (call after the env is reset)."""
        self.queue, self.tabu, self.phase, self.push, self.wait = [], [], "choose", None, 0

    def act(self) -> np.ndarray:
        """Next action (target pusher position) for the env's current state."""
        for _ in range(4):
            if self.queue:
                break
            if self.phase == "choose":
                self._choose()
            elif self.phase == "arrive":
                self._arrive()
            else:
                self._push()
        if not self.queue:
            self.queue = [np.array(self.env.agent.position)]
        return np.clip(np.asarray(self.queue.pop(0), dtype=np.float64), 0.0, 512.0)
