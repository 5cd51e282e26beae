"""Is the loop stable, and with what margin: the closed loop linearized as it runs, its poles,
its margins per joint, and the growth of a long simulation.

The linearized loop (:mod:`~pidga.analysis.linear`), its gain, phase and delay margins and
poles (:mod:`~pidga.analysis.margins`), the analysis of a gain set over the poses of a task
(:mod:`~pidga.analysis.stability`) and the long-horizon growth check
(:mod:`~pidga.analysis.growth`).

Layer 4, beside :mod:`pidga.outputs`: may import :mod:`pidga.sim`, :mod:`pidga.control`,
:mod:`pidga.model` and :mod:`pidga.exceptions`.
"""
