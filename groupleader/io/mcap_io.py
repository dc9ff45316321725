"""MCAP robot logs in and out: one import point for sources, the pipeline and the CLI.

Reading lives in :mod:`groupleader.io.mcap_read` (ROS 2 / Foxglove image topics -> Frames), writing in
:mod:`groupleader.io.mcap_write` (results as foxglove.ImageAnnotations over foxglove.CompressedImage).
"""

from groupleader.io.mcap_read import (
    IMAGE_SCHEMAS,
    RAW_ENCODINGS,
    TopicInfo,
    compressed_to_bgr,
    image_topics,
    iter_mcap_frames,
    list_topics,
    mcap_info,
    raw_to_bgr,
)
from groupleader.io.mcap_write import McapResultWriter, foxglove_message_class

__all__ = [
    "IMAGE_SCHEMAS", "RAW_ENCODINGS", "TopicInfo", "compressed_to_bgr", "image_topics", "iter_mcap_frames",
    "list_topics", "mcap_info", "raw_to_bgr", "McapResultWriter", "foxglove_message_class",
]
