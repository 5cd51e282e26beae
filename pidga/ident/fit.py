"""Fit what dominates joint control from a log: armature, viscous and Coulomb friction, a payload.

The model of the measured effort of joint ``j`` (all terms linear in the parameters):

    tau_j = RNEA_URDF(q, v, a)_j + Ia_j a_j + Fv_j v_j + Fc_j tanh(v_j / vs)
            + Y_b(q, v, a)_j . pi_payload

``RNEA_URDF`` is Pinocchio's inverse dynamics of the URDF as given (no armature), ``vs`` the
velocity scale of pidga's smoothed Coulomb friction (:class:`pidga.sim.config.SimConfig`), and
``Y_b`` the columns of Pinocchio's joint torque regressor (``computeJointTorqueRegressor``)
for the body ``b`` the payload is fixed to. The payload is a point mass ``m`` at ``c``: its
regressor parameters are ``m``, the first moment ``h = m c`` (both fitted) and its rotational
inertia about the joint origin ``(|h|^2 I - h h^T) / m`` (moved to the known side and updated
from the last estimate, :data:`PAYLOAD_ITERATIONS` times).

How: positions are filtered and differentiated by :mod:`pidga.ident.filtering`, efforts
filtered alike; the filtered log is decimated to :data:`RATE_PER_CUTOFF` samples per cutoff
period (so neighbouring rows are nearly independent and the standard errors mean what they
say) and its last ``holdout`` fraction kept out of the fit. Weighted least squares: each joint's
rows weighted by the inverse of its residual standard deviation from a first, unweighted fit.
Armature, friction and mass are physical only >= 0: a negative estimate is held at 0 and the
rest refitted. Each parameter's standard error comes from a covariance that holds for the
coloured residuals of a real log, whose model error is correlated over seconds: the
heteroscedasticity-and-autocorrelation-consistent (Newey-West, Bartlett kernel) sandwich
``A^-1 S A^-1`` over the time rows, with a bandwidth of :data:`HAC_SECONDS`, never below the
white-noise ``s^2 (W^T W)^-1``.

A log that cannot identify a parameter is refused, naming it (:class:`NotExcited`): a joint
that did not move, or parameters the regressor cannot tell apart (a singular value of the
column-scaled regressor below :data:`MIN_SINGULAR` of the largest).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from pidga.exceptions import ConfigError
from pidga.ident import inertial as links
from pidga.ident.filtering import CUTOFF, ORDER, derivatives, lowpass
from pidga.ident.log import JointLog
from pidga.ident.lsq import NotExcited, solve
from pidga.model.robot import Robot

#: Parameter kinds per joint, their units, and the payload's.
JOINT_KINDS = {"armature": "kg*m^2", "damping": "N*m*s/rad", "friction": "N*m"}
PAYLOAD_KINDS = {"mass": "kg", "mx": "kg*m", "my": "kg*m", "mz": "kg*m"}
#: A rigid payload's rotational inertia about the joint frame's origin, in Pinocchio's
#: dynamic-parameter order (after ``m, m c``).
RIGID_KINDS = {"ixx": "kg*m^2", "ixy": "kg*m^2", "iyy": "kg*m^2", "ixz": "kg*m^2", "iyz": "kg*m^2", "izz": "kg*m^2"}
#: Decimated rate, in samples per cutoff period (4: twice the Nyquist rate of the filtered log).
RATE_PER_CUTOFF = 4.0
#: Refusal threshold: joint velocity RMS [rad/s or m/s] (the relative singular value's is
#: :data:`pidga.ident.lsq.MIN_SINGULAR`).
MIN_MOTION = 1e-3
PAYLOAD_ITERATIONS = 4
#: The relative accuracy an estimate cannot beat whatever the log's length: the bias of
#: differentiating logged positions and of the logged arm's own time stepping (0.5 % on
#: armature measured on clean stand-in logs, far below the noise-only standard error's reach),
#: added in quadrature to each joint parameter's standard error.
REL_FLOOR = 0.01
#: Bandwidth of the autocorrelation-consistent covariance [s]: residual correlation this long
#: (the slow model error of a foreign log) widens the standard errors.
HAC_SECONDS = 2.0
#: The velocity whose tanh is the Coulomb column is filtered at this multiple of the cutoff.
COULOMB_CUTOFF_FACTOR = 4.0


@dataclass(frozen=True)
class IdentConfig:
    """What to identify and how.

    Attributes:
        params: Which of ``armature``, ``damping``, ``friction``, ``payload`` and ``inertial``
            (the links' base inertial parameters, :mod:`pidga.ident.inertial`) to fit (the
            others keep the URDF's values: damping and friction as written, no armature or payload).
        payload_frame: Link the payload is fixed to; ``None``: the child link of the last
            controlled joint (the flange side, as robust scenarios place it).
        cutoff: Zero-phase low-pass cutoff [Hz]; order: its Butterworth order.
        holdout: Fraction of the log, at its end, kept out of the fit to check it.
        trim: Seconds dropped at each end (filter edge effects); ``None``: two cutoff periods.
        coulomb_velocity: ``vs`` of the Coulomb model [rad/s or m/s].
        slow: With friction fitted, a joint's samples slower than this [rad/s or m/s] are
            left out (its friction sticks there: no smooth model holds).
        removed: The payload's mass may be negative (a tool or hand the URDF has and the arm
            does not), down to the mass of the body it is fixed to (which stays physical).
    """

    params: tuple[str, ...] = ("armature", "damping", "friction", "payload")
    payload_frame: str | None = None
    cutoff: float = CUTOFF
    order: int = ORDER
    holdout: float = 0.25
    trim: float | None = None
    coulomb_velocity: float = 1e-2
    slow: float = 0.05
    removed: bool = False

    def __post_init__(self) -> None:
        unknown = [p for p in self.params if p not in (*JOINT_KINDS, "payload", "rigid", "inertial")]
        if unknown or not self.params:
            raise ConfigError(
                "--params",
                f"must name some of armature, damping, friction, payload, rigid, inertial; got {self.params}",
            )
        if "rigid" in self.params and "payload" in self.params:
            raise ConfigError("--params", "give payload (a point mass) or rigid (with its inertia), not both")
        if ("payload" in self.params or "rigid" in self.params) and "inertial" in self.params:
            raise ConfigError(
                "--params", "give payload or inertial, not both: a payload is a change of the last body's inertia"
            )
        if not 0 < self.holdout < 0.9:
            raise ConfigError("--holdout", f"must be a fraction in (0, 0.9), got {self.holdout:g}")


@dataclass(frozen=True, repr=False)
class Identified:
    """The fit (units in :data:`JOINT_KINDS` and :data:`PAYLOAD_KINDS`).

    Attributes:
        joint_names: The controlled joints.
        names, values, std: Every fitted parameter (``"<joint>.armature"``, ...,
            ``"payload.mass"``, ``"payload.mx"``...), its estimate and standard error.
        armature, damping, friction: Per joint ``(n,)``: fitted, else the URDF's.
        payload: ``{"frame", "mass", "mass_std", "com", "com_std"}`` (centre of mass in the
            frame's axes [m]) or ``None``.
        condition: Condition number of the column-scaled weighted regressor.
        rms_fit, rms_holdout: Per joint RMS effort residual on the fitted and held-out samples.
        rms_effort: Per joint RMS of the held-out measured effort (the residual's scale).
        at_zero: Parameters held at 0 (their unconstrained estimate was negative).
        motion: Per joint RMS velocity of the log [rad/s or m/s].
        holdout_t, holdout_measured, holdout_predicted: The held-out samples, for plots.
        samples, holdout_samples, rate: Rows (samples) fitted and held out; the decimated rate [Hz].
        log_samples: Samples in the log as read; rows_left_out: joint rows of the fitted
            samples left out (near a velocity reversal, with friction fitted).
        config: The settings of the fit.
        inertial: The links' identified inertial parameters (:class:`pidga.ident.inertial.InertialFit`),
            or ``None`` when not asked for.
    """

    joint_names: tuple[str, ...]
    names: tuple[str, ...]
    values: np.ndarray
    std: np.ndarray
    armature: np.ndarray
    damping: np.ndarray
    friction: np.ndarray
    payload: dict[str, object] | None
    condition: float
    rms_fit: np.ndarray
    rms_holdout: np.ndarray
    rms_effort: np.ndarray
    at_zero: tuple[str, ...]
    motion: np.ndarray
    holdout_t: np.ndarray = field(repr=False)
    holdout_measured: np.ndarray = field(repr=False)
    holdout_predicted: np.ndarray = field(repr=False)
    samples: int = 0
    holdout_samples: int = 0
    rate: float = 0.0
    config: IdentConfig = field(default_factory=IdentConfig)
    inertial: links.InertialFit | None = None
    log_samples: int = 0
    rows_left_out: int = 0

    def __repr__(self) -> str:
        """One line: parameters fitted, the worst held-out residual share, samples."""
        share = float((self.rms_holdout / np.maximum(self.rms_effort, 1e-300)).max())
        return (f"Identified({len(self.joint_names)} joints, {len(self.names)} parameters, worst held-out residual "
                f"{share:.1%}, {self.samples} samples fitted)")  # fmt: skip


def identify(robot: Robot, log: JointLog, config: IdentConfig | None = None) -> Identified:
    """Fit ``config.params`` of ``robot`` to ``log`` (see the module docstring)."""
    config = config or IdentConfig()
    n, dt = robot.n, log.dt
    qf, v, a = derivatives(log.q, dt, config.cutoff, config.order)
    tau = lowpass(log.tau, dt, config.cutoff, config.order)
    # The Coulomb column is filtered, not computed from the filtered velocity: near a reversal
    # the low-passed tanh(v) is not tanh of the low-passed v (and would bias the armature).
    fast = min(COULOMB_CUTOFF_FACTOR * config.cutoff, 0.4 / dt)
    v_fast = derivatives(log.q, dt, fast, config.order)[1]
    coulomb = lowpass(np.tanh(v_fast / config.coulomb_velocity), dt, config.cutoff, config.order)
    step = max(1, int(round(1.0 / (RATE_PER_CUTOFF * config.cutoff * dt))))
    trim = int(round((2.0 / config.cutoff if config.trim is None else config.trim) / dt))
    keep = np.arange(trim, log.t.size - trim, step)
    if keep.size < 20:
        raise ConfigError(
            "--log", f"{log.source}: too short ({log.t[-1]:.3g} s) to fit at a {config.cutoff:g} Hz cutoff"
        )
    motion = np.sqrt(np.mean(v[keep] ** 2, axis=0))
    joint_kinds = [k for k in JOINT_KINDS if k in config.params]
    still = [robot.joint_names[j] for j in range(n) if motion[j] < MIN_MOTION]
    if still and joint_kinds:
        raise NotExcited(
            "--log", f"{log.source}: joint {still[0]} did not move "
            f"(velocity RMS {motion[robot.joint_names.index(still[0])]:.2g}): "
            f"its {', '.join(joint_kinds)} cannot be identified; leave it out with --joints or run an excitation "
            "(pidga excite)",
        )  # fmt: skip
    model = robot.model.copy()
    model.armature[:] = 0.0
    data = model.createData()
    rigid = "rigid" in config.params
    payload = payload_body(robot, model, config) if ("payload" in config.params or rigid) else None
    rows = [dynamics_row(model, data, robot, qf[k], v[k], a[k], payload) for k in keep]
    known = np.array([r[0] for r in rows])  # (K, n)
    y_pay = np.array([r[1] for r in rows]) if payload else None  # (K, n, 10)
    columns, names = regressor_columns(
        robot, v[keep], a[keep], y_pay, joint_kinds, config.coulomb_velocity, coulomb[keep], rigid
    )
    measured = tau[keep]
    split = int(round(keep.size * (1.0 - config.holdout)))
    fit_rows, out_rows = slice(0, split), slice(split, keep.size)
    fitted_bodies: np.ndarray | None = None
    if "inertial" in config.params:
        y_all = links.regressor(model, data, robot, qf[keep], v[keep], a[keep])
        extra, fitted_bodies, kept = links.body_columns(model, y_all, columns, robot.joint_names)
        columns = np.concatenate([columns, extra], axis=2)
        names = names + [f"{robot.joint_names[b]}.mass_scale" for b in fitted_bodies]

    # A joint's rows near its velocity reversals say little but how friction sticks (which no
    # smooth model holds): with friction fitted, they are left out of the fit.
    use = np.ones((keep.size, n))
    if "friction" in config.params:
        use = (np.abs(v_fast[keep]) >= config.slow).astype(float)
    theta = np.zeros(len(names))
    point = payload is not None and not rigid  # a point mass: its inertia follows m and h
    for _ in range(PAYLOAD_ITERATIONS if point else 1):
        rot = _rotational(theta, names, y_pay) if point else 0.0
        target = (measured - known - rot) * use
        lag = max(1, int(round(HAC_SECONDS / (step * dt))))
        theta, cov, at_zero, cond = solve(
            columns[fit_rows] * use[fit_rows, :, None], target[fit_rows], names, lag, config.removed
        )
    if payload is not None and config.removed:
        carried = float(model.inertias[payload.joint].mass)
        taken = -float(theta[names.index("payload.mass")])
        if taken > carried:
            raise ConfigError("--params", f"the fit takes {taken:.3g} kg off {payload.frame}, whose body has "
                              f"{carried:.3g} kg: not physical")  # fmt: skip
    fit_body = None
    if fitted_bodies is not None:
        first = len(names) - fitted_bodies.size
        scale, scale_std = np.ones(n), np.zeros(n)
        scale[fitted_bodies] = 1.0 + theta[first:]
        scale_std[fitted_bodies] = np.sqrt(np.maximum(np.diag(cov)[first:], 0.0))
        fit_body = links.InertialFit(robot.joint_names, scale, scale_std, kept)
    predicted = known + np.einsum("knp,p->kn", columns, theta) + (_rotational(theta, names, y_pay) if point else 0.0)
    if rigid and payload is not None:
        _check_rigid(theta, names, payload)
    resid = measured - predicted
    joint_param = np.array([nm.endswith(tuple("." + k for k in JOINT_KINDS)) or nm == "payload.mass" for nm in names])
    floor = np.where(joint_param, REL_FLOOR * np.abs(theta), 0.0)
    std = np.sqrt(np.maximum(np.diag(cov), 0.0) + floor**2)
    out = dict(zip(names, theta, strict=True))
    per_joint = {k: np.array([out.get(f"{j}.{k}", np.nan) for j in robot.joint_names]) for k in JOINT_KINDS}
    return Identified(
        joint_names=robot.joint_names,
        names=tuple(names),
        values=theta,
        std=std,
        armature=np.where(np.isnan(per_joint["armature"]), 0.0, per_joint["armature"]),
        damping=np.where(np.isnan(per_joint["damping"]), robot.damping, per_joint["damping"]),
        friction=np.where(np.isnan(per_joint["friction"]), robot.friction, per_joint["friction"]),
        payload=_payload_result(theta, cov, names, payload) if payload else None,
        inertial=fit_body,
        condition=cond,
        rms_fit=np.sqrt(np.mean(resid[fit_rows] ** 2, axis=0)),
        rms_holdout=np.sqrt(np.mean(resid[out_rows] ** 2, axis=0)),
        rms_effort=np.sqrt(np.mean(measured[out_rows] ** 2, axis=0)),
        at_zero=at_zero,
        motion=motion,
        holdout_t=log.t[keep][out_rows],
        holdout_measured=measured[out_rows],
        holdout_predicted=predicted[out_rows],
        samples=split,
        holdout_samples=keep.size - split,
        rate=1.0 / (step * dt),
        config=config,
        log_samples=int(log.t.size),
        rows_left_out=int(np.count_nonzero(use[fit_rows] == 0)),
    )


@dataclass(frozen=True)
class PayloadBody:
    frame: str
    joint: int  # Pinocchio joint id the frame moves with
    rotation: np.ndarray  # frame axes in the joint frame
    offset: np.ndarray  # frame origin in the joint frame [m]


def payload_body(robot: Robot, model: pin.Model, config: IdentConfig) -> PayloadBody:
    import xml.etree.ElementTree as ET

    from pidga.model.urdf_edit import child_link

    frame = config.payload_frame or child_link(ET.fromstring(robot.urdf_xml), robot.joint_names[-1])
    if not model.existFrame(frame):
        raise ConfigError("--payload-frame", f"'{frame}' is not a link of {robot.name}")
    f = model.frames[model.getFrameId(frame)]
    return PayloadBody(frame, int(f.parentJoint), np.array(f.placement.rotation), np.array(f.placement.translation))


def dynamics_row(model, data, robot, q, v, a, payload):  # type: ignore[no-untyped-def]
    q_pin = robot.to_pin_q(q)
    known = np.array(pin.rnea(model, data, q_pin, v, a)).reshape(model.nv)
    if payload is None:
        return known, None
    y = np.asarray(pin.computeJointTorqueRegressor(model, data, q_pin, v, a)).reshape(model.nv, -1)
    b = payload.joint - 1
    return known, np.array(y[:, 10 * b : 10 * b + 10])


def regressor_columns(robot, v, a, y_pay, kinds, vs, coulomb=None, rigid=False):  # type: ignore[no-untyped-def]
    """The regressor ``(K, n, p)`` of the fitted parameters and their names (``coulomb``: the
    Coulomb column as filtered, default ``tanh(v / vs)``)."""
    k_rows, n = v.shape
    cols, names = [], []
    signal = {"armature": a, "damping": v, "friction": np.tanh(v / vs) if coulomb is None else coulomb}
    for kind in kinds:
        for j, name in enumerate(robot.joint_names):
            c = np.zeros((k_rows, n))
            c[:, j] = signal[kind][:, j]
            cols.append(c)
            names.append(f"{name}.{kind}")
    if y_pay is not None:
        for i, kind in enumerate([*PAYLOAD_KINDS, *(RIGID_KINDS if rigid else ())]):
            cols.append(y_pay[:, :, i])
            names.append(f"payload.{kind}")
    return np.stack(cols, axis=2), names


def _rotational(theta, names, y_pay):  # type: ignore[no-untyped-def]
    """The point-mass payload's rotational-inertia torque ``(K, n)`` at the estimate ``theta``."""
    i = names.index("payload.mass")
    m, h = theta[i], theta[i + 1 : i + 4]
    if abs(m) <= 1e-9:
        return np.zeros(y_pay.shape[:2])
    hx, hy, hz = h
    inertia = np.array([hy * hy + hz * hz, -hx * hy, hx * hx + hz * hz, -hx * hz, -hy * hz, hx * hx + hy * hy]) / m
    return y_pay[:, :, 4:10] @ inertia


def _check_rigid(theta, names, payload: PayloadBody) -> None:  # type: ignore[no-untyped-def]
    """Refuse a rigid payload that is no physical body: its pseudo-inertia matrix must be
    positive definite (Wensing et al. 2017: positive mass, and moments that satisfy the
    triangle inequality about the centre of mass)."""
    i = names.index("payload.mass")
    params = np.asarray(theta[i : i + 10], dtype=float)
    pseudo = (
        np.asarray(pin.PseudoInertia.FromDynamicParameters(params).toMatrix()) if np.isfinite(params).all() else None
    )
    smallest = float(np.linalg.eigvalsh(pseudo).min()) if pseudo is not None and np.isfinite(pseudo).all() else -1.0
    if params[0] <= 0 or smallest <= 0:
        raise ConfigError("--params", f"the rigid payload fit on {payload.frame} is no physical body (mass "
                          f"{params[0]:.3g} kg, smallest pseudo-inertia eigenvalue {smallest:.3g})")  # fmt: skip


def _payload_result(theta, cov, names, payload: PayloadBody) -> dict[str, object]:  # type: ignore[no-untyped-def]
    i = names.index("payload.mass")
    m = float(theta[i])
    h = theta[i + 1 : i + 4]
    block = cov[i : i + 4, i : i + 4]
    if abs(m) <= 1e-9:
        com, com_std = np.zeros(3), np.full(3, math.inf)
    else:
        c_joint = h / m
        jac = np.hstack([-h[:, None] / m**2, np.eye(3) / m])  # d c / d (m, h)
        c_cov = jac @ block @ jac.T
        r = payload.rotation
        com = r.T @ (c_joint - payload.offset)
        com_std = np.sqrt(np.maximum(np.diag(r.T @ c_cov @ r), 0.0))
    out: dict[str, object] = {
        "frame": payload.frame,
        "mass": m,
        "mass_std": float(math.sqrt(max(block[0, 0], 0.0))),
        "com": com,
        "com_std": com_std,
    }
    if "payload.ixx" in names:  # rigid: its rotational inertia about its centre, in the frame's axes
        body = pin.Inertia.FromDynamicParameters(np.asarray(theta[i : i + 10], dtype=float))
        r = payload.rotation
        out["inertia"] = r.T @ np.asarray(body.inertia) @ r
    return out
