"""The order of the stages: the only place that knows it.

Modules: ``video`` (a video through motion, people, matching, roles and the leader, yielding
:class:`~groupleader.core.types.FrameResult`), ``tracks`` (roles and groups from given
trajectories, no video), ``schedule`` (decode on a thread of its own), ``batch`` (many videos
at once), ``demo`` (the embedded default), ``synth_tracks`` (trajectory files read for the renderer), ``runner`` and
``evaluate`` (what ``evaluate`` and ``compare`` do, analysing where a manifest asks). ``params`` assembles every stage's parameters into one
``AnalyzeParams``, the object written to ``params.json``.
"""
