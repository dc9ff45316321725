"""Input and output: frame sources, robot logs (MCAP) in and out, the run folder and its provenance.

Keeps the run folder's contract: ``detections.csv``, ``motion.csv``, ``leader.csv``,
``frames.csv``, ``groups.csv`` and ``params.json`` (every parameter, its hash, each table's
SHA-256, ``"partial": true`` until a run ends); a run folder is whole or marked partial, an
output never overwrites an input, two runs never share a folder. Frames from 1, boxes in input
pixels. Modules: ``sources`` (video, image folders, MOT sequences, MCAP topics), ``mcap_read``,
``mcap_write``, ``mcap_io``, ``outputs`` (the run writer), ``runfolder`` (partial runs, their
messages), ``provenance`` (hashes, atomic writes), ``replay`` (a run folder read back), ``inspect`` (what a recording holds).
"""
