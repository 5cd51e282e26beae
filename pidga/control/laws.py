"""The control laws of the controllers tuned gains end up in, simulated exactly.

pidga can tune for the law of the controller that will run the gains, not only for the
paper's textbook PID:

``"paper"``
    ``tau = Kp e + Ki int(e) dt + Kd (v_ref - v)``, clipped at the effort limit with optional
    clamping anti-windup (:func:`pidga.control.controller.pid_law`). What Drake's ``PidController``
    computes (without the clip).

``"ros2-jtc"``
    ros2_control's ``joint_trajectory_controller`` (and ``pid_controller``) on an effort
    interface: ``tau = k_ff v_ref + p e + i_term + d (v_ref - v)`` with ``control_toolbox``'s
    PID, run once per controller period (:func:`ros2_law`). How the integral is clamped
    depends on the ROS 2 distribution:

    - ``humble`` (control_toolbox 3.x): the i-term ``i_term += i dt e`` is updated *before*
      the command and only its contribution is clamped, ``clamp(i_term, -i_clamp, i_clamp)``
      (the JTC builds its PIDs without anti-windup, so the state itself is not bounded);
    - ``jazzy`` and ``kilted`` (control_toolbox with ``antiwindup_strategy``): the command
      uses the i-term of the previous period; the PID output is clamped to
      ``[u_clamp_min, u_clamp_max]``; the i-term is then advanced per the strategy
      (``conditional_integration``: not while saturated and pushing further the same way;
      ``none``: always) and clamped to ``[i_clamp_min, i_clamp_max]``.

``"mjcf-position"``
    A MuJoCo ``<position>`` actuator: ``tau = kp (q_ref - q) - kv v``, clipped at its
    ``forcerange``; no integral term (``Ki`` is dropped), no derivative of the reference.

The law is chosen by :attr:`pidga.control.controller.PIDConfig.law`; the formats each law exports to
are in :mod:`pidga.deploy.export`.
"""

from __future__ import annotations

from numba import njit

#: The laws pidga simulates: its own (the paper's), ros2_control's and MuJoCo's.
LAWS = ("paper", "ros2-jtc", "mjcf-position")
#: ROS 2 targets whose ``control_toolbox`` PID and joint_trajectory_controller ``"ros2-jtc"``
#: reproduces, as ranges of ros2_controllers releases (each checked against the files of the
#: tag named in :data:`RELEASE`, kept in ``tests/deploy/data/upstream``):
#:
#: - ``humble``: 2.x; Humble's PID, the velocity feed-forward read from the reference now;
#: - ``jazzy-4.16``: 4.0.0-4.16.0; Humble's PID, feed-forward read now (``state_desired_``);
#: - ``jazzy-4.26``: 4.17.0-4.26.0; Humble's PID, feed-forward read one controller period
#:   ahead (``command_next_``);
#: - ``jazzy``: 4.27.0 on (control_toolbox 4.5.0 on): ``i_clamp_max/min``, ``u_clamp_*``,
#:   ``antiwindup_strategy``, feed-forward one period ahead;
#: - ``kilted``: 5.x, as ``jazzy``; ``rolling``: master (6.x), as ``kilted``.
DISTROS = ("humble", "jazzy-4.16", "jazzy-4.26", "jazzy", "kilted", "rolling")
#: The targets that run Humble's PID (the integral updated first, its contribution clamped).
LEGACY = ("humble", "jazzy-4.16", "jazzy-4.26")
#: The targets whose joint_trajectory_controller reads the velocity feed-forward from the
#: reference now (``state_desired_``); the others read it one period ahead (``command_next_``).
FEEDFORWARD_NOW = ("humble", "jazzy-4.16")
#: The git ref of each target's parameter files (a release branch, the last tag of a range, or master).
REF = {"jazzy-4.16": "4.16.0", "jazzy-4.26": "4.26.0", "rolling": "master"}
#: The ros2_controllers release each target was checked against (its files are test data).
RELEASE = {
    "humble": "2.54.0", "jazzy-4.16": "4.16.0", "jazzy-4.26": "4.26.0", "jazzy": "4.42.1", "kilted": "5.17.0",
    "rolling": "master",
}  # fmt: skip
#: The default distribution (the current long-term-support release).
DEFAULT_DISTRO = "jazzy"

#: Law codes as the compiled loop reads them.
PAPER, ROS2, MJCF_POSITION = 0, 1, 2

#: Upstream definitions of the parameters each exported format uses; ``{branch}`` is the ROS 2
#: distribution's release branch (``humble``, ``jazzy``, ``kilted``), a release tag, or master (rolling).
UPSTREAM = {
    "ros2-jtc": "https://github.com/ros-controls/ros2_controllers/blob/{branch}/joint_trajectory_controller/src/"
    "joint_trajectory_controller_parameters.yaml",
    "ros2-pid": "https://github.com/ros-controls/ros2_controllers/blob/{branch}/pid_controller/src/pid_controller.yaml",
    "control_toolbox": "https://github.com/ros-controls/control_toolbox/blob/{branch}/control_toolbox/src/pid.cpp",
    "mjcf": "https://mujoco.readthedocs.io/en/stable/XMLreference.html#actuator-position",
    "drake": "https://drake.mit.edu/doxygen_cxx/classdrake_1_1systems_1_1controllers_1_1_pid_controller.html",
}


def upstream(fmt: str, distro: str | None = None) -> str:
    """The link to ``fmt``'s parameter definitions, on ``distro``'s release branch."""
    distro = distro or DEFAULT_DISTRO
    return UPSTREAM[fmt].format(branch=REF.get(distro, distro))


def wraps(law: str) -> bool:
    """Whether the controller ``law`` stands for wraps a continuous joint's error into
    [-pi, pi) (the short way round): ros2_control's controllers do (``angle_wraparound``, and
    Jazzy's and later JTCs from the URDF's joint type); a MuJoCo position actuator, given the
    target angle as ``ctrl``, and Drake's ``PidController`` (error ``x_d - x``) do not, and turn
    the long way when the target is more than pi away."""
    return law == "ros2-jtc"


def law_code(law: str) -> int:
    """The compiled loop's code of ``law`` (one of :data:`LAWS`)."""
    return LAWS.index(law)


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def ros2_law(
    kp: float,
    ki: float,
    kd: float,
    e: float,
    i_term: float,
    de: float,
    velocity_feedforward: float,
    feedforward: float,
    alive: bool,
    legacy: bool,
    conditional: bool,
    saturate: bool,
    limit: float,
    i_clamp: float,
    period: float,
) -> tuple[float, float]:  # pragma: no cover - compiled
    """One period of control_toolbox's PID inside the joint_trajectory_controller.

    Args:
        kp, ki, kd: The ``p``, ``i``, ``d`` gains.
        e: Position error ``q_ref - q``; ``de`` the velocity error ``v_ref - v``.
        i_term: The integral contribution [N*m or N] after the previous period.
        velocity_feedforward: ``ff_velocity_scale * v_ref`` [N*m or N].
        feedforward: Torque added after the PID (gravity feed-forward).
        alive: False for a diverged individual, whose torque is 0.
        legacy: Humble's integral (updated first, contribution clamped, state unbounded).
        conditional: ``antiwindup_strategy: conditional_integration`` (else ``none``).
        saturate, limit: The drive's effort limit, which is also the PID's ``u_clamp``.
        i_clamp: Integral clamp [N*m or N] (symmetric).
        period: Controller period [s].

    Returns:
        ``(torque, i_term)``: the torque applied and the i-term for the next period.
    """
    if legacy:
        i_term = i_term + ki * period * e
        u = kp * e + min(max(i_term, -i_clamp), i_clamp) + kd * de
    else:
        unsat = kp * e + i_term + kd * de
        u = min(max(unsat, -limit), limit) if saturate else unsat
        if not (conditional and u != unsat and e * unsat > 0):
            i_term = i_term + ki * period * e
        i_term = min(max(i_term, -i_clamp), i_clamp)
    u += velocity_feedforward + feedforward
    if not alive:
        u = 0.0
    if saturate:
        u = min(max(u, -limit), limit)
    return u, i_term
