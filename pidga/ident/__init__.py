"""Identification of the real arm from its own logs: the log (:mod:`~pidga.ident.log`: CSV or
rosbag2), the zero-phase filter (:mod:`~pidga.ident.filtering`), the fit of armature, friction
and a payload (:mod:`~pidga.ident.fit`), the excitation that makes a log identify them
(:mod:`~pidga.ident.excite`), and the identified robot as a folder pidga loads
(:mod:`~pidga.ident.store`, :mod:`~pidga.ident.report`).

Layer 5, beside :mod:`pidga.tuning` (neither imports the other): may import
:mod:`pidga.outputs` (its report), :mod:`pidga.sim`, :mod:`pidga.optim` (the excitation's
search), :mod:`pidga.control`, :mod:`pidga.model` and :mod:`pidga.exceptions`.
"""
