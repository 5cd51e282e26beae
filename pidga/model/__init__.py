"""The robot and where it comes from: a Pinocchio model of the controlled joints.

:mod:`~pidga.model.robot` (:func:`load_robot`, :class:`Robot`), its sources (a URDF file or
text, an example-robot-data name, a ``pinocchio.Model``), the URDF's checks and edits
(:mod:`~pidga.model.urdf`), Pinocchio model checks (:mod:`~pidga.model.pinmodel`) and a model
written back as URDF (:mod:`~pidga.model.model_urdf`).

Layer 1, the lowest: imports only :mod:`pidga.exceptions` of pidga.
"""
