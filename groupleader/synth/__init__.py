"""Synthetic museum scenes with scripted guides, visitors, cameramen and false positives.

Rendered with exact ground truth (boxes, roles, the leader's true velocity) so every rule of the
role logic (paper 4.2, the cases of 6.4) can be tested without real footage. Modules:
``figure`` (articulated person drawing), ``room`` (background, noise, camera shake),
``scenarios`` (fixed scripts), ``camera`` (a robot's moving camera: pan, walk), ``trajectories``
(the figures walking given real trajectories over a real background), ``render`` (frames,
``video.mp4``, ``gt.csv``, ``scene.json``).
"""
