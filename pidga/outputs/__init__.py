"""What a run leaves for people to read: files, figures, the report and the replay.

``results.json`` and atomic writes (:mod:`~pidga.outputs.results`), figures
(:mod:`~pidga.outputs.plots`), the HTML report (:mod:`~pidga.outputs.report`), the Meshcat viewer,
its layout and server (:mod:`~pidga.outputs.viewer`, :mod:`~pidga.outputs.viewer_layout`,
:mod:`~pidga.outputs.meshcat_server`). They only read plain results (a
:class:`~pidga.sim.result.SimResult`, the JSON of a run), never run a search.

Layer 4: may import :mod:`pidga.sim`, :mod:`pidga.optim`, :mod:`pidga.control`,
:mod:`pidga.model` and :mod:`pidga.exceptions`.
"""
