"""Finding what moves and who is there on one frame: the paper's detection stages and ours.

Modules: ``motion`` (three-frame differencing, paper 4.1), ``people`` (HOG with non-maximum
suppression, paper 3.2) and ``pyramid`` (its pyramid level by level), ``noise`` (the sensor's noise, measured once per video,
and the blur before HOG it calls for), ``ssd`` and ``ssd_weights``
(a second detector), ``camera`` (the camera's own
motion, estimated from the background), ``detectors`` (the detector a run uses), ``strategy`` (which frames the
detector runs on), ``resolution`` (the working resolution), ``propagate`` (boxes between
detections). Every detector returns :class:`~groupleader.core.types.Detections` in the pixels of
the image it was given; the pipeline scales back to input pixels.
"""
