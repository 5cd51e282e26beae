"""Black-box optimizers that know nothing of robots.

The ask/tell :class:`~pidga.optim.optimizer.Optimizer` protocol, the real-coded GA and its
operators (:mod:`~pidga.optim.ga`, :mod:`~pidga.optim.operators`), CMA-ES, differential
evolution and random search (:mod:`~pidga.optim.cmaes`, :mod:`~pidga.optim.de`,
:mod:`~pidga.optim.random_search`) over a box (:mod:`~pidga.optim.space`), chosen by name in
:mod:`~pidga.optim.methods`; and the records that compare them (:mod:`~pidga.optim.comparison`).

Layer 3, beside :mod:`pidga.sim`: imports only :mod:`pidga.exceptions` of pidga.
"""
