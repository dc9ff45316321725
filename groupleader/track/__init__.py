"""Who is who across frames, and where the leader goes.

Modules: ``matching`` (the paper's nearest-box matching, 3.2, and the IoU association shared with
evaluation), ``tracking`` (our person tracker: Kalman filter, gated Hungarian matching, colour
re-identification), ``dsst`` (the leader's correlation tracker, Danelljan et al. 2014),
``leader`` (checks of the tracked box against the person boxes and the motion mask, paper 5),
``heading`` (the leader's direction from Farneback flow, paper Fig. 10). Stateful stages have
``update(...)``, called on every frame, empty input allowed.
"""
