"""Pictures of a run: annotated frames in the paper's colours, with a legend and group outlines.

Reads only :class:`~groupleader.core.types.FrameResult` values (live from the pipeline or read
back from a run folder by :mod:`groupleader.io.replay`); boxes are drawn in input pixels.
Modules: ``annotate`` (boxes, labels, legend, the annotated video), ``group_shapes`` (outlines and
colours of groups, shared with the MCAP writer).
"""
