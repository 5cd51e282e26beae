"""Identification of the real arm from its own logs: the log (:mod:`~pidga.ident.log`: CSV or
rosbag2), the zero-phase filter (:mod:`~pidga.ident.filtering`), the fit of armature, friction
and a payload (:mod:`~pidga.ident.fit`, its least squares :mod:`~pidga.ident.lsq`), the model
chosen by held-out error and the refusal of a fit that fails its own check
(:mod:`~pidga.ident.select`), the excitation that makes a log identify them
(:mod:`~pidga.ident.excite`), and the identified robot as a folder pidga loads
(:mod:`~pidga.ident.store`, :mod:`~pidga.ident.report`).

Layer 5, beside :mod:`pidga.tuning` (neither imports the other): may import
:mod:`pidga.outputs` (its report), :mod:`pidga.sim`, :mod:`pidga.optim` (the excitation's
search), :mod:`pidga.control`, :mod:`pidga.model` and :mod:`pidga.exceptions`.
"""
