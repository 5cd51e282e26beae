"""Tuning: an optimizer searching the gains of a robot, and the run around it.

The objective and settings (:mod:`~pidga.tuning.objective`, :mod:`~pidga.tuning.config`),
:func:`~pidga.tuning.tune.tune` and its result (:mod:`~pidga.tuning.record`), the run's folder,
checkpoints and signals (:mod:`~pidga.tuning.run`, :mod:`~pidga.tuning.checkpoint`), scenarios,
constraints and robust costs (:mod:`~pidga.tuning.scenarios`, :mod:`~pidga.tuning.constraints`,
:mod:`~pidga.tuning.robust`), optimizers side by side (:mod:`~pidga.tuning.compare`), workers
and Dask (:mod:`~pidga.tuning.distributed`), the robots' presets and the warnings that matter
(:mod:`~pidga.tuning.presets`, :mod:`~pidga.tuning.diagnostics`).

Layer 5: may import :mod:`pidga.outputs` (a run writes them), :mod:`pidga.sim`,
:mod:`pidga.optim`, :mod:`pidga.control`, :mod:`pidga.model` and :mod:`pidga.exceptions`.
"""
