"""Fixed scene scripts mirroring the cases of paper 4.2 (Transitory / Stationary, Soft / Hard)
and the failures of 6.4 (Video 3 "keeping pace", the cameraman controversy, false positives).

A script is a tuple of :class:`Actor` s: where each person stands on frame 1, when they walk
(:class:`Move`) and when they gesture (:class:`Gesture`). The seed varies looks, positions by a
few pixels and start frames by a frame or two, never the order of events a scenario is about.
Frames are 1-based throughout.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from groupleader.core.types import LEADER, MEMBER, NON_MEMBER
from groupleader.synth.figure import FigureStyle
from groupleader.synth.room import Prop, display_case, luminance

#: Scenario name -> one-line description (the CLI's ``synth --list``).
SCENARIOS: dict[str, str] = {
    "transitory": "Transitory state (4.2): the guide starts walking first, two visitors follow a "
    "few frames later, a cameraman trails behind; the guide stops and gestures.",
    "stationary-soft": "Stationary Soft case (4.2): three visitors stand still around the guide, "
    "who starts gesturing after a while.",
    "stationary-hard": "Stationary Hard case (4.2, 6.4): only the guide is fully visible; one visitor "
    "stays behind a display case, one steps out from behind it later, one walks in from the frame edge.",
    "all-move": "Video 3 failure (6.4): guide, visitors and cameraman all start walking on the same "
    "frame at the same speed.",
    "cameraman": "Cameraman controversy (6.4): a cameraman close to the group starts moving before "
    "the guide and faster, then keeps ~120 px ahead of the group; he is a non-member.",
    "false-positive": "False positives (4.2, 6.4): a static poster of a person (non-member, "
    "static=1) and a passer-by walking alone, beside a stationary group whose guide gestures.",
}

#: Default scene lengths (frames at 25 fps).
DEFAULT_FRAMES: dict[str, int] = {
    "transitory": 150,
    "stationary-soft": 150,
    "stationary-hard": 150,
    "all-move": 120,
    "cameraman": 150,
    "false-positive": 150,
}

# A gesture raises the arm (and lowers it) over this many frames. Walking starts at full speed:
# a ramp of sub-pixel steps would leave the GT box unchanged on the scripted start frame.
RAMP_FRAMES = 4
# Walking speed in px/frame: ~0.7 m/s for a 1.7 m person 200 px tall at 25 fps, a tour's pace.
WALK = 1.8

_SKINS = ((150, 180, 225), (120, 150, 200), (90, 120, 170), (60, 85, 125), (45, 60, 95))
_HAIRS = ((25, 25, 30), (30, 50, 80), (40, 40, 45), (90, 110, 140), (20, 20, 20))
_SHIRTS = (
    (110, 40, 20), (40, 40, 170), (50, 110, 40), (30, 30, 30), (40, 30, 110), (70, 70, 70),
    (40, 150, 200), (120, 110, 30), (235, 235, 235), (100, 60, 130),
)
_TROUSERS = ((110, 70, 40), (25, 25, 30), (30, 50, 80), (60, 60, 60), (120, 160, 180), (170, 190, 200))
_SHOES = ((20, 20, 20), (30, 40, 60), (200, 200, 200))


@dataclass(frozen=True)
class Move:
    """Walk with velocity (vx, vy) px/frame on frames start..stop: the position of frame k is the
    position of frame k-1 plus the velocity, so ``start`` is the first frame that differs."""

    start: int
    stop: int
    vx: float
    vy: float = 0.0


@dataclass(frozen=True)
class Gesture:
    """Raise the forearm and wave on frames start..stop."""

    start: int
    stop: int


@dataclass(frozen=True)
class Actor:
    """One person of a script. (x, y): sole midpoint on frame 1. static: a picture of a person
    (poster), drawn on the wall behind everyone, that never moves."""

    id: int
    name: str
    role: str
    x: float
    y: float
    style: FigureStyle
    facing: int = 1
    moves: tuple[Move, ...] = ()
    gestures: tuple[Gesture, ...] = ()
    static: bool = False


#: Light poster boards (x, y, w, h) painted on the wall before the scenario's figures are placed.
#: The poster hangs above head height, so passers-by do not hide it and the group is not cut by it.
POSTER_BOARDS: dict[str, tuple[int, int, int, int]] = {"false-positive": (478, 22, 124, 218)}


@dataclass(frozen=True)
class Script:
    """A scenario's actors and the props drawn in depth order with them."""

    name: str
    actors: tuple[Actor, ...]
    props: tuple[Prop, ...] = ()


def _pick(rng: np.random.Generator, options) -> tuple[int, int, int]:
    return tuple(int(v) for v in options[int(rng.integers(len(options)))])


def random_style(
    rng: np.random.Generator, *, feet_y: float, wall, floor, height: float | None = None
) -> FigureStyle:
    """Random clothes and size; clothes contrast with the wall (shirt) and floor (trousers) so
    the figure's outline has the gradients HOG needs. Height grows with the sole row (depth)."""
    if height is None:
        height = 200.0 * feet_y / 440.0 * float(rng.uniform(0.95, 1.05))
    while True:
        shirt = _pick(rng, _SHIRTS)
        if abs(luminance(shirt) - luminance(wall)) >= 60:
            break
    while True:
        trousers = _pick(rng, _TROUSERS)
        if abs(luminance(trousers) - luminance(floor)) >= 40:
            break
    return FigureStyle(
        height=float(height),
        build=float(rng.uniform(0.92, 1.08)),
        skin=_pick(rng, _SKINS),
        hair=_pick(rng, _HAIRS),
        shirt=shirt,
        trousers=trousers,
        shoes=_pick(rng, _SHOES),
        long_sleeves=bool(rng.random() < 0.7),
    )


class _Cast:
    """Helper that numbers actors and draws their looks from one generator."""

    def __init__(self, rng: np.random.Generator, wall, floor):
        self.rng, self.wall, self.floor = rng, wall, floor
        self.actors: list[Actor] = []

    def jitter(self, v: float, by: float = 6.0) -> float:
        return v + float(self.rng.uniform(-by, by))

    def add(self, name: str, role: str, x: float, y: float, **kw) -> Actor:
        height = kw.pop("height", None)
        style = random_style(self.rng, feet_y=y, wall=self.wall, floor=self.floor, height=height)
        actor = Actor(id=len(self.actors) + 1, name=name, role=role, x=self.jitter(x), y=y, style=style, **kw)
        self.actors.append(actor)
        return actor


def _walk(start: int, frames: int, vx: float, vy: float = 0.0) -> tuple[Move, ...]:
    return (Move(start=start, stop=start + frames - 1, vx=vx, vy=vy),)


def build_script(name: str, rng: np.random.Generator, *, wall, floor, width: int, height: int) -> Script:
    """The script of scenario ``name`` (a key of :data:`SCENARIOS`)."""
    c = _Cast(rng, wall, floor)
    r = lambda lo, hi: int(rng.integers(lo, hi + 1))  # noqa: E731 - inclusive int draw
    if name == "transitory":
        s = r(8, 12)
        walk = 80  # the guide ends ~530 px: far enough from the edge for the HOG window
        c.add("guide", LEADER, 390, 442, moves=_walk(s, walk, WALK), gestures=(Gesture(s + walk + 8, s + walk + 32),))
        c.add("visitor-1", MEMBER, 275, 422, moves=_walk(s + r(4, 6), walk, WALK))
        c.add("visitor-2", MEMBER, 160, 458, moves=_walk(s + r(7, 9), walk, WALK))
        c.add("cameraman", NON_MEMBER, 48, 436, moves=_walk(s + r(14, 18), walk, WALK))
        return Script(name, tuple(c.actors))
    if name == "stationary-soft":
        g = r(38, 44)
        c.add("visitor-1", MEMBER, 95, 432)
        c.add("visitor-2", MEMBER, 212, 456)
        c.add("guide", LEADER, 350, 440, facing=-1, gestures=(Gesture(g, g + 35), Gesture(g + 60, g + 90)))
        c.add("visitor-3", MEMBER, 478, 428, facing=-1)
        # keep the ids ordered left to right as on screen; the guide is not id 1 on purpose
        return Script(name, tuple(c.actors))
    if name == "stationary-hard":
        g = r(28, 34)
        out = r(78, 84)
        case = display_case(x=55, top=int(0.63 * height), width=275, base=448, rng=rng)
        c.add("visitor-1", MEMBER, 150, 412)
        c.add("visitor-2", MEMBER, 262, 404, moves=_walk(out, 75, 1.5))
        c.add("guide", LEADER, 495, 446, facing=-1, gestures=(Gesture(g, g + 32), Gesture(g + 70, g + 100)))
        c.add("visitor-3", MEMBER, -15, 452, moves=_walk(out + r(4, 8), 60, 1.5))
        return Script(name, tuple(c.actors), props=(case,))
    if name == "all-move":
        s = r(6, 10)
        walk = 80
        c.add("guide", LEADER, 390, 442, moves=_walk(s, walk, WALK))
        c.add("visitor-1", MEMBER, 275, 422, moves=_walk(s, walk, WALK))
        c.add("visitor-2", MEMBER, 160, 458, moves=_walk(s, walk, WALK))
        c.add("cameraman", NON_MEMBER, 48, 436, moves=_walk(s, walk, WALK))
        return Script(name, tuple(c.actors))
    if name == "cameraman":
        s = r(14, 18)
        walk = 70
        c.add("guide", LEADER, 300, 442, moves=_walk(s, walk, 1.6), gestures=(Gesture(s + walk + 10, s + walk + 35),))
        c.add("visitor-1", MEMBER, 188, 424, moves=_walk(s + r(3, 5), walk, 1.6))
        c.add("visitor-2", MEMBER, 78, 458, moves=_walk(s + r(5, 7), walk, 1.6))
        # starts before the guide and faster (to get out of the group's way), then matches pace
        cs = s - r(5, 8)
        c.add(
            "cameraman",
            NON_MEMBER,
            400,
            450,
            moves=(Move(cs, cs + 19, 2.4), Move(cs + 20, s + walk - 1, 1.6)),
        )
        return Script(name, tuple(c.actors))
    if name == "false-positive":
        g = r(28, 34)
        poster = POSTER_BOARDS[name]
        c.add("visitor-1", MEMBER, 88, 440)
        c.add("guide", LEADER, 205, 452, gestures=(Gesture(g, g + 32), Gesture(g + 70, g + 95)))
        c.add("visitor-2", MEMBER, 322, 430, facing=-1)
        c.add("poster", NON_MEMBER, poster[0] + poster[2] / 2, poster[1] + poster[3] - 12, height=184.0, static=True)
        p0 = r(40, 46)
        c.add("passer-by", NON_MEMBER, width + 45, 468, facing=-1, moves=_walk(p0, 150, -2.6))
        return Script(name, tuple(c.actors))
    raise KeyError(name)


@dataclass(frozen=True)
class Track:
    """Per-frame state of one actor over n frames (index i = frame i+1).

    xy: (n, 2) sole midpoint. phase, swing, gesture, wave: (n,) gait/arm state. facing: (n,) +-1.
    velocity: (n, 2) position(k) - position(k-1), zero on frame 1.
    """

    xy: np.ndarray
    velocity: np.ndarray
    phase: np.ndarray
    swing: np.ndarray
    gesture: np.ndarray
    wave: np.ndarray
    facing: np.ndarray


def actor_track(actor: Actor, n: int) -> Track:
    """Integrate an actor's script over frames 1..n (gait phase from walked distance)."""
    vel = np.zeros((n, 2))
    for m in actor.moves:
        for k in range(max(2, m.start), min(n, m.stop) + 1):
            vel[k - 1] += (m.vx, m.vy)
    xy = np.array([actor.x, actor.y]) + np.cumsum(vel, axis=0)
    speed = np.hypot(vel[:, 0], vel[:, 1])
    # one gait cycle (two steps) per half body height walked
    phase = 2 * math.pi * np.cumsum(speed) / (0.5 * actor.style.height)
    # stride amplitude follows the recent speed, so legs close gradually after a stop
    window = 6
    csum = np.concatenate([[0.0], np.cumsum(speed)])
    idx = np.arange(1, n + 1)
    recent = (csum[idx] - csum[np.maximum(0, idx - window)]) / window
    swing = np.clip(recent / 1.2, 0.0, 1.0)
    gesture = np.zeros(n)
    wave = np.zeros(n)
    for g in actor.gestures:
        for k in range(max(1, g.start), min(n, g.stop + RAMP_FRAMES) + 1):
            up = min(1.0, (k - g.start + 1) / RAMP_FRAMES)
            down = min(1.0, max(0.0, (g.stop + RAMP_FRAMES - k) / RAMP_FRAMES))
            gesture[k - 1] = max(gesture[k - 1], min(up, down))
            # waving at ~2 Hz (12-frame period at 25 fps)
            wave[k - 1] = 0.35 * math.sin(2 * math.pi * (k - g.start) / 12.0)
    facing = np.full(n, 1 if actor.facing >= 0 else -1)
    moving = np.abs(vel[:, 0]) > 1e-9
    facing[moving] = np.where(vel[moving, 0] > 0, 1, -1)
    return Track(xy=xy, velocity=vel, phase=phase, swing=swing, gesture=gesture, wave=wave, facing=facing)
