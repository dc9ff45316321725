"""Values, errors and helpers every stage shares; imports nothing else of groupleader.

Owns the contracts between stages: frames are numbered from 1 (as in MOT ``gt.txt``); boxes are
``x, y, w, h`` in pixels with the top-left corner at ``(x, y)``; roles are spelled ``leader``,
``member``, ``non-member`` (plus ``potential-member`` and ``unassigned`` while undecided).
Modules: ``types`` (Frame, MotionBox, Detections, FrameResult), ``errors`` (the one-line errors the
CLI turns into exit codes), ``progress`` (the progress bar), ``params`` (what every stage's frozen
parameter dataclass shares: ranges, choices, ``to_dict``).
"""
