"""Gains onto the controller a robot runs: export, import, and the same run in MuJoCo.

A gain set with its law (:mod:`~pidga.deploy.gainset`), files for ros2_control, MuJoCo and
Drake (:mod:`~pidga.deploy.export`, :mod:`~pidga.deploy.mjcf`), gains read back from such
files (:mod:`~pidga.deploy.importer`), and verification in MuJoCo (:mod:`~pidga.deploy.verify`).

Layer 6: may import :mod:`pidga.tuning` and everything below it.
"""
