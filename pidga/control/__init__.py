"""The controller as it runs: gains, the PID law, what it senses and what it commands.

Gains and their batches (:mod:`~pidga.control.gains`), the PID law and its options
(:mod:`~pidga.control.controller`), the target controllers' laws (ros2_control per release,
MuJoCo's actuator: :mod:`~pidga.control.laws`), the sensor chain (:mod:`~pidga.control.sensors`)
and the actuator (:mod:`~pidga.control.actuators`).

Layer 2: may import :mod:`pidga.model` and :mod:`pidga.exceptions`.
"""

from pidga.control.jit_cache import configure

configure()  # before any kernel is defined: compiled code is cached per version of its sources
