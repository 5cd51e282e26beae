"""The closed loop in time: B controllers on one robot, simulated together.

The plant (:mod:`~pidga.sim.dynamics`, Pinocchio's ABA; :mod:`~pidga.sim.native` and its
``csrc/``, the compiled batch), the time stepping (:mod:`~pidga.sim.integrators`,
:mod:`~pidga.sim.native_rollout`), the arrays of one run (:mod:`~pidga.sim.rollout`), running
costs (:mod:`~pidga.sim.accumulators`), reference motions and tasks (:mod:`~pidga.sim.reference`,
:mod:`~pidga.sim.task`), metrics (:mod:`~pidga.sim.metrics`), :func:`~pidga.sim.simulate.simulate`
with its settings and result (:mod:`~pidga.sim.config`, :mod:`~pidga.sim.result`), threads and
memory checks (:mod:`~pidga.sim.threads`, :mod:`~pidga.sim.resources`).

Layer 3: may import :mod:`pidga.control`, :mod:`pidga.model` and :mod:`pidga.exceptions`;
never :mod:`pidga.optim` (the two are independent).
"""
