"""Scenarios: the tasks the arm does times the models it may really be.

A :class:`Scenario` is one task on one :class:`ModelVariant`. Variants are real models: the
robot's URDF edited (a payload link fixed to a frame, each link's mass and inertia scaled, the
joints' damping and friction scaled) and loaded again by :func:`pidga.load_robot`, so M, C and
G change consistently and worker processes rebuild them from plain text. A
:class:`ScenarioSpace` says what to draw: tasks (the nominal one, random reachable moves, a
CSV trajectory, or given ones) and ranges of the model parameters, sampled by a seeded Latin
hypercube; :func:`draw` turns it into scenarios, a different ``seed`` giving the held-out set.
"""

from __future__ import annotations

import csv
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pidga.exceptions import ConfigError
from pidga.model.robot import Robot, RobotSpec, load_robot
from pidga.model.urdf_edit import PAYLOAD_LINK, add_payload, child_link
from pidga.sim.reference import QuinticMove, Sampled
from pidga.sim.task import SETTLE_TIME, Task, move_time

#: The model parameters a :class:`ScenarioSpace` can draw from ``(low, high)`` ranges.
#: Most random moves or model variants a space may draw.
MAX_DRAWS = 1000
RANGES = ("payload", "mass_scale", "damping_scale", "friction_scale", "armature_scale")


@dataclass(frozen=True)
class ModelVariant:
    """How one model differs from the URDF.

    Attributes:
        payload: Mass [kg] rigidly attached to ``payload_frame`` (0: none); on a robot that
            already carries a pidga payload (an identified one), added to its mass (may be < 0).
        payload_com: Its centre of mass in that link's frame [m].
        payload_inertia: Its rotational inertia about the centre of mass [kg*m^2] (diagonal).
        payload_frame: The link it is fixed to; ``None``: the child link of the last controlled joint.
        mass_scale: Factor on each link's mass and inertia: one number for every link, or one
            per link of the URDF in file order.
        damping_scale, friction_scale: Factors on every joint's URDF damping and friction.
        armature: Each controlled joint's armature [kg*m^2 or kg] (one value for all, or one
            per joint); ``None``: the robot's.
        armature_scale: Factor on every joint's armature (after ``armature``).
    """

    payload: float = 0.0
    payload_com: tuple[float, float, float] = (0.0, 0.0, 0.0)
    payload_inertia: tuple[float, float, float] = (0.0, 0.0, 0.0)
    payload_frame: str | None = None
    mass_scale: float | tuple[float, ...] = 1.0
    damping_scale: float = 1.0
    friction_scale: float = 1.0
    armature: float | tuple[float, ...] | None = None
    armature_scale: float = 1.0

    @property
    def nominal(self) -> bool:
        """The URDF itself."""
        scales = np.atleast_1d(np.asarray(self.mass_scale, dtype=float))
        same = self.damping_scale == 1 and self.friction_scale == 1 and self.armature_scale == 1
        return bool(self.payload == 0 and np.all(scales == 1) and same and self.armature is None)

    def describe(self) -> str:
        if self.nominal:
            return "nominal model"
        parts = []
        if self.payload:
            parts.append(f"payload {self.payload:.3g} kg")
        scales = np.atleast_1d(np.asarray(self.mass_scale, dtype=float))
        if np.any(scales != 1):
            parts.append(f"mass x{scales.min():.3g}" + (f"..{scales.max():.3g}" if np.ptp(scales) > 0 else ""))
        if self.damping_scale != 1:
            parts.append(f"damping x{self.damping_scale:.3g}")
        if self.friction_scale != 1:
            parts.append(f"friction x{self.friction_scale:.3g}")
        if self.armature is not None:
            values = np.atleast_1d(np.asarray(self.armature, dtype=float))
            parts.append(f"armature {values.min():.3g}" + (f"..{values.max():.3g}" if np.ptp(values) > 0 else ""))
        if self.armature_scale != 1:
            parts.append(f"armature x{self.armature_scale:.3g}")
        return ", ".join(parts)


@dataclass(frozen=True)
class Scenario:
    """One task on one model variant."""

    task: Task
    variant: ModelVariant = field(default_factory=ModelVariant)
    name: str = "nominal"


@dataclass(frozen=True)
class ScenarioSpace:
    """What to draw scenarios from.

    Attributes:
        tasks: Tasks given explicitly; default: the robot's nominal task.
        moves: Number of random reachable point-to-point moves added (seeded).
        trajectory: CSV file ``t,<joint>...`` (header with the joint names) of a reference to add.
        payload, mass_scale, damping_scale, friction_scale, armature_scale: ``(low, high)``
            ranges; ``None``: not varied.
        payload_frame: Link the payload is fixed to (default: the last controlled link).
        payload_com: The payload's centre of mass in that link's frame [m].
        payload_inertia: Its principal moments about the centre of mass [kg*m^2].
        models: Model variants listed explicitly (added after the nominal model, before the drawn ones).
        samples: Model variants drawn (the nominal model is always one more, first).
        seed: Seed of the draws; the held-out set uses another.
    """

    tasks: tuple[Task, ...] = ()
    moves: int = 0
    trajectory: str | None = None
    payload: tuple[float, float] | None = None
    mass_scale: tuple[float, float] | None = None
    damping_scale: tuple[float, float] | None = None
    friction_scale: tuple[float, float] | None = None
    armature_scale: tuple[float, float] | None = None
    payload_frame: str | None = None
    payload_com: tuple[float, float, float] = (0.0, 0.0, 0.0)
    payload_inertia: tuple[float, float, float] = (0.0, 0.0, 0.0)
    models: tuple[ModelVariant, ...] = ()
    samples: int = 0
    seed: int = 0

    def __post_init__(self) -> None:
        for name in RANGES:
            span = getattr(self, name)
            if span is None:
                continue
            lo, hi = (float(x) for x in span)
            floor = -math.inf if name == "payload" else 0.0  # a carried payload may get lighter
            if not (math.isfinite(lo) and math.isfinite(hi)) or lo > hi or lo < floor or (name == "payload" and hi < 0):
                raise ConfigError(name, f"needs 0 <= LOW <= HIGH, got {lo:g}:{hi:g}")
            object.__setattr__(self, name, (lo, hi))
        for name in ("moves", "samples", "seed"):
            if int(getattr(self, name)) < 0:
                raise ConfigError(name, f"must be >= 0, got {getattr(self, name)}")
        for name in ("moves", "samples"):
            if int(getattr(self, name)) > MAX_DRAWS:
                raise ConfigError(
                    name, f"{getattr(self, name)} is more than pidga runs ({MAX_DRAWS}): every one is simulated for "
                    "every individual of every generation (and every model variant is a model built)",
                )  # fmt: skip
        if self.trajectory is not None and not str(self.trajectory).strip():
            raise ConfigError("trajectory", "must name a CSV file")
        varied = any(getattr(self, k) is not None for k in RANGES)
        if self.samples and not varied:
            raise ConfigError("samples", "draws model variants, but no range is given (payload, mass_scale, ...)")
        if varied and not self.samples:
            raise ConfigError("samples", "a model range is given: say how many variants to draw (samples >= 1)")

    @property
    def active(self) -> bool:
        """More than the nominal task on the nominal model (a task given explicitly counts:
        it replaces the nominal one)."""
        return bool(self.tasks or self.moves or self.trajectory or self.samples or self.models)


def latin_hypercube(count: int, dims: int, rng: np.random.Generator) -> np.ndarray:
    """``count`` points in ``[0, 1)^dims``, one in each of ``count`` strata per dimension."""
    u = (np.argsort(rng.random((dims, count)), axis=1).T + rng.random((count, dims))) / max(count, 1)
    return u


def variants(space: ScenarioSpace, n_links: int, seed: int) -> list[ModelVariant]:
    """The nominal model, then ``space.samples`` variants from a Latin hypercube over the ranges."""
    rng = np.random.default_rng(seed)
    scalars = ("payload", "damping_scale", "friction_scale", "armature_scale")
    ranges = [(k, getattr(space, k)) for k in scalars if getattr(space, k)]
    dims = len(ranges) + (n_links if space.mass_scale else 0)
    u = latin_hypercube(space.samples, dims, rng) if space.samples else np.zeros((0, dims))
    payload: dict[str, Any] = {
        "payload_frame": space.payload_frame,
        "payload_com": space.payload_com,
        "payload_inertia": space.payload_inertia,
    }
    out = [ModelVariant(payload_frame=space.payload_frame), *space.models]
    for row in u:
        values: dict[str, Any] = {k: lo + (hi - lo) * x for (k, (lo, hi)), x in zip(ranges, row, strict=False)}
        if space.mass_scale:
            lo, hi = space.mass_scale
            values["mass_scale"] = tuple(float(lo + (hi - lo) * x) for x in row[len(ranges) :])
        out.append(ModelVariant(**payload, **values))
    return out


def variant_urdf(robot: Robot, variant: ModelVariant) -> str:
    """``robot``'s URDF with the variant applied (see the module docstring)."""
    root = ET.fromstring(robot.urdf_xml)
    links = root.findall("link")
    scales = np.broadcast_to(np.asarray(variant.mass_scale, dtype=float), (len(links),))
    for link, s in zip(links, scales, strict=True):
        inertial = link.find("inertial")
        if inertial is None or s == 1:
            continue
        mass = inertial.find("mass")
        if mass is not None:
            mass.set("value", repr(float(mass.get("value", "0")) * float(s)))
        inertia = inertial.find("inertia")
        if inertia is not None:
            for key in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"):
                value = inertia.get(key)
                if value is not None:
                    inertia.set(key, repr(float(value) * float(s)))
    for joint in root.findall("joint"):
        dyn = joint.find("dynamics")
        if dyn is None:
            continue
        for key, s in (("damping", variant.damping_scale), ("friction", variant.friction_scale)):
            value = dyn.get(key)
            if value is not None:
                dyn.set(key, repr(float(value) * float(s)))
    carried = next((link for link in links if link.get("name") == PAYLOAD_LINK), None)
    if variant.payload != 0 and carried is not None:  # an identified robot: its payload changes
        mass = carried.find("inertial/mass")
        total = float(mass.get("value", "0")) + variant.payload if mass is not None else -1.0
        if mass is None or total <= 0:
            raise ConfigError("payload", f"{variant.payload:g} kg leaves {robot.name}'s payload without mass")
        mass.set("value", repr(float(total)))
    elif variant.payload > 0:
        frame = variant.payload_frame or child_link(root, robot.joint_names[-1])
        add_payload(root, frame, variant.payload, variant.payload_com, variant.payload_inertia, robot.name)
    return ET.tostring(root, encoding="unicode")


def variant_robot(robot: Robot, variant: ModelVariant) -> Robot:
    """The robot of a variant (the robot itself for the nominal model)."""
    if variant.nominal:
        return robot
    spec = robot.spec()
    armature = robot.armature if variant.armature is None else variant.armature
    armature = np.broadcast_to(np.asarray(armature, dtype=float), (robot.n,)) * variant.armature_scale
    return load_robot(
        RobotSpec(
            variant_urdf(robot, variant),
            f"{robot.source} ({variant.describe()})",
            spec.joints,
            spec.locked,
            spec.home,
            spec.package_dirs,
            tuple(float(a) for a in armature),
        )  # fmt: skip
    )


def random_moves(robot: Robot, count: int, seed: int, margin: float = 0.1) -> list[Task]:
    """``count`` quintic moves between random poses inside the limits (``margin`` of each range
    kept free; unbounded joints within a turn of home), each timed by :func:`move_time`."""
    rng = np.random.default_rng(seed)
    lo = np.where(np.isfinite(robot.lower), robot.lower, robot.home - math.pi)
    hi = np.where(np.isfinite(robot.upper), robot.upper, robot.home + math.pi)
    lo, hi = lo + margin * (hi - lo), hi - margin * (hi - lo)
    tasks = []
    for _ in range(count):
        q0, target = rng.uniform(lo, hi), rng.uniform(lo, hi)
        t_move = move_time(robot, q0, target)
        tasks.append(Task(q0=q0, reference=QuinticMove(q0, target, t_move), duration=t_move + SETTLE_TIME))
    return tasks


def trajectory_task(robot: Robot, path: str | Path) -> Task:
    """The task of following a CSV trajectory: header ``t,<joint>,...`` naming every controlled
    joint (in any order), then one row per sample [s, rad or m]; starts at rest at its first row."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError("trajectory", f"{p}: no such file")
    try:
        with p.open(newline="", encoding="utf-8") as handle:
            rows = [r for r in csv.reader(handle) if any(c.strip() for c in r)]  # blank lines skipped
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise ConfigError("trajectory", f"{p}: cannot be read ({exc})") from None
    if len(rows) < 3:
        raise ConfigError("trajectory", f"{p}: needs a header and at least two rows")
    header = [h.strip() for h in rows[0]]
    if header[0].lower() not in ("t", "time"):
        raise ConfigError("trajectory", f"{p}: the first column must be 't' (time [s]), got '{header[0]}'")
    missing = [j for j in robot.joint_names if j not in header]
    if missing:
        raise ConfigError("trajectory", f"{p}: no column for joint '{missing[0]}' (header: {', '.join(header)})")
    try:
        data = np.array([[float(x) for x in row] for row in rows[1:] if row], dtype=float)
    except ValueError as exc:
        raise ConfigError("trajectory", f"{p}: {exc}") from None
    if data.shape[1] != len(header):
        raise ConfigError("trajectory", f"{p}: rows have {data.shape[1]} values for {len(header)} columns")
    times = data[:, 0] - data[0, 0]
    positions = data[:, [header.index(j) for j in robot.joint_names]]
    try:
        reference = Sampled(times, positions)
    except ConfigError as exc:
        raise ConfigError("trajectory", f"{p}: column t: {exc.problem}") from None
    for j, name in enumerate(robot.joint_names):
        outside = np.nonzero((positions[:, j] < robot.lower[j] - 1e-9) | (positions[:, j] > robot.upper[j] + 1e-9))[0]
        if outside.size:
            row = int(outside[0])
            raise ConfigError(
                "trajectory",
                f"{p}: row {row + 2}: joint '{name}' = {positions[row, j]:g} is outside its limits "
                f"[{robot.lower[j]:g}, {robot.upper[j]:g}]",
            )
    return Task(q0=positions[0], reference=reference, duration=float(times[-1]))


def draw(robot: Robot, nominal: Task, space: ScenarioSpace, seed: int | None = None) -> list[Scenario]:
    """Every task of ``space`` on every model variant drawn with ``seed`` (default the
    space's); the nominal task on the nominal model comes first."""
    seed = space.seed if seed is None else seed
    tasks = [(f"task {i + 1}", t) for i, t in enumerate(space.tasks)] or [("nominal task", nominal)]
    tasks += [(f"move {i + 1}", t) for i, t in enumerate(random_moves(robot, space.moves, seed + 7919))]
    if space.trajectory:
        tasks.append((f"trajectory {Path(space.trajectory).name}", trajectory_task(robot, space.trajectory)))
    n_links = len(ET.fromstring(robot.urdf_xml).findall("link"))
    out = []
    for v_index, variant in enumerate(variants(space, n_links, seed)):
        model = "nominal model" if v_index == 0 else f"model {v_index} ({variant.describe()})"
        out += [Scenario(task, variant, f"{name}, {model}") for name, task in tasks]
    return out
