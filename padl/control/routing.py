"""Routing around blocks: a waypoint beside a block that stands in the way to the target.

The location and strike policies see only their own target. When another block stands within
`clearance` of the straight path from the character to the target (its footprint taken as a
circle of its half-diagonal), the controller aims the policy at a waypoint beside that block
first: the block's centre moved sideways, across the path, by its radius plus the clearance
plus the character's own half-width, on the side the character already leans to. The point is
kept until the character reaches or passes it; then the target takes over. With an approach
distance (the strike's), the target takes over only after an approach point: on the line from
where the detour began to the target, that far short of the target, so that the policy meets the
target head-on, as it does from a standing start, instead of at the glancing angle the detour
leaves it at.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

CLEARANCE = 0.5  # m between the path and a block's footprint circle
BODY_HALF_WIDTH = 0.3  # m: the character's own half-width, added to a waypoint's offset


@dataclass
class Obstacle:
    """A block on the floor: its centre (x, y) and the radius of its footprint circle."""

    name: str
    centre: tuple[float, float]
    radius: float


def keep_off(ob: Obstacle, clearance: float) -> float:
    """How far the character's centre stays from `ob`'s centre: the block's radius, the clearance
    and the character's half-width."""
    return ob.radius + clearance + BODY_HALF_WIDTH


def path_distance(start: tuple[float, float], end: tuple[float, float], point: tuple[float, float]) -> tuple[float, float]:
    """(distance from `point` to the segment start-end, the point's position along it as a share
    of its length, unclamped)."""
    dx, dy = end[0] - start[0], end[1] - start[1]
    length2 = dx * dx + dy * dy
    px, py = point[0] - start[0], point[1] - start[1]
    along = (px * dx + py * dy) / length2 if length2 > 0 else 0.0
    t = min(max(along, 0.0), 1.0)
    return math.hypot(px - t * dx, py - t * dy), along


def blocking(start: tuple[float, float], target: tuple[float, float], obstacles: list[Obstacle],
             clearance: float = CLEARANCE) -> Obstacle | None:
    """The first obstacle (nearest along the path) within `clearance` of the path to `target`,
    ahead of the character and short of the target; None when the way is clear."""
    hits = []
    for ob in obstacles:
        dist, along = path_distance(start, target, ob.centre)
        if 0.0 < along < 1.0 and dist < keep_off(ob, clearance):
            hits.append((along, ob))
    return min(hits, key=lambda h: h[0])[1] if hits else None


def side_of(start: tuple[float, float], target: tuple[float, float], point: tuple[float, float]) -> int:
    """+1 when `point` lies left of the line from start to target (about +z), -1 right (0 on it)."""
    cross = (target[0] - start[0]) * (point[1] - start[1]) - (target[1] - start[1]) * (point[0] - start[0])
    return (cross > 0) - (cross < 0)


def waypoint(start: tuple[float, float], target: tuple[float, float], ob: Obstacle, side: int,
             clearance: float = CLEARANCE) -> tuple[float, float]:
    """The point beside `ob` on `side` (+1: left of the path, -1: right) to pass it by."""
    dx, dy = target[0] - start[0], target[1] - start[1]
    norm = math.hypot(dx, dy) or 1.0
    nx, ny = -dy / norm, dx / norm  # the path's left
    offset = side * keep_off(ob, clearance)
    return ob.centre[0] + offset * nx, ob.centre[1] + offset * ny


REACH = 0.6  # m: a waypoint this close counts as reached


def approach_point(origin: tuple[float, float], target: tuple[float, float],
                   distance: float) -> tuple[float, float] | None:
    """The point `distance` short of `target` on the line from `origin`; None when the target
    is too near `origin` for one (within `distance` + REACH)."""
    dx, dy = target[0] - origin[0], target[1] - origin[1]
    length = math.hypot(dx, dy)
    if distance <= 0 or length <= distance + REACH:
        return None
    return target[0] - distance * dx / length, target[1] - distance * dy / length


def _done_with(start: tuple[float, float], point: tuple[float, float], target: tuple[float, float]) -> bool:
    """Whether a character at `start` has reached `point` (within REACH) or passed it on its way
    to `target`."""
    beyond = (start[0] - point[0]) * (target[0] - point[0]) + (start[1] - point[1]) * (target[1] - point[1]) > 0
    return beyond or math.hypot(start[0] - point[0], start[1] - point[1]) <= REACH


class Router:
    """The waypoint (or None: straight to the target) for each character. A detour, once chosen,
    keeps its point until the character comes within REACH of it or passes it (its progress
    towards the target goes beyond the point); that block then counts as passed for this target.
    An approach point (`aim`'s `approach_m`) follows a detour the same way."""

    def __init__(self, clearance: float = CLEARANCE):
        self.clearance = clearance
        # (character, target) -> (block, point, where the character was when it was chosen)
        self._detours: dict[tuple[int, str], tuple[str, tuple[float, float], tuple[float, float]]] = {}
        self._approach: dict[tuple[int, str], tuple[float, float]] = {}
        self._passed: dict[tuple[int, str], set[str]] = {}

    def reset(self) -> None:
        self._detours.clear()
        self._approach.clear()
        self._passed.clear()

    def detour(self, character: int, target_name: str) -> str | None:
        """The block the character is routing around now, if any."""
        found = self._detours.get((character, target_name))
        return found[0] if found else None

    def approach(self, character: int, target_name: str) -> tuple[float, float] | None:
        """The approach point the character is heading for now, if any."""
        return self._approach.get((character, target_name))

    def aim(self, character: int, start: tuple[float, float], target_name: str, target: tuple[float, float],
            obstacles: list[Obstacle], approach_m: float = 0.0) -> tuple[float, float] | None:
        """The point the character at `start` heads for on its way to `target` (None: the target
        itself). `approach_m` > 0: after a detour, an approach point that far short of the target
        on the line from where the detour began (`approach_point`)."""
        key = (character, target_name)
        passed = self._passed.setdefault(key, set())
        if key in self._detours:
            block, point, origin = self._detours[key]
            if not _done_with(start, point, target):
                return point
            passed.add(block)
            del self._detours[key]
            after = approach_point(origin, target, approach_m)
            if after is not None and all(math.dist(after, o.centre) > keep_off(o, self.clearance)
                                         for o in obstacles if o.name != target_name):
                self._approach[key] = after  # (none where it would stand on another block)
        ob = blocking(start, target, [o for o in obstacles if o.name != target_name and o.name not in passed],
                      self.clearance)
        if ob is not None:
            # pass on the side away from the block's centre, where the character already leans
            point = waypoint(start, target, ob, -side_of(start, target, ob.centre) or 1, self.clearance)
            self._detours[key] = (ob.name, point, start)
            self._approach.pop(key, None)
            return point
        if key in self._approach:
            point = self._approach[key]
            if not _done_with(start, point, target):
                return point
            del self._approach[key]
        return None
