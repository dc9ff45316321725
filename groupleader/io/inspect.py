"""What a recording holds, before it is analysed (``groupleader inspect``): an MCAP log's topics
(image topics marked, and the odometry and tf topics that carry the robot's own motion), a video's
frames that really decode, an image folder's or MOT sequence's images and frame rate."""

from __future__ import annotations

from datetime import UTC
from pathlib import Path


def describe(path: str | Path) -> list[str]:
    """The lines ``groupleader inspect PATH`` prints. Raises InputError where nothing decodes."""
    lines: list[str] = []
    from groupleader.core.errors import InputError
    from groupleader.io.mcap_read import mcap_info
    from groupleader.io.sources import open_source

    if Path(path).suffix.lower() == ".mcap":
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # damage is printed below as a line of its own
            info = mcap_info(path)
        lines.append(f"{info['path']}: MCAP, profile {info['profile'] or '-'}, {info['size_bytes']} bytes, "
                   f"{info['message_count']} messages" + ("" if info["indexed"] else ", not indexed"))
        if info["truncated"]:
            lines.append(f"  truncated: {info['truncated']}")
        if info["start_ns"] is not None:
            from datetime import datetime

            utc = datetime.fromtimestamp(info["start_ns"] / 1e9, tz=UTC).strftime("%Y-%m-%d %H:%M:%S UTC")
            lines.append(f"  time: {info['start_ns'] / 1e9:.3f} .. {info['end_ns'] / 1e9:.3f} s "
                       f"({info['duration_s']:.3f} s, starts {utc})")
        for t in info["topics"]:
            mark = "  [image]" if t["image"] else (f"  [{t['motion']}]" if t["motion"] else "")
            lines.append(f"  {t['topic']}  {t['schema_name'] or '-'}  {t['message_encoding']}  {t['count']}{mark}")
        if info["motion_topics"]:
            lines.append(f"  robot motion: {', '.join(info['motion_topics'])} (not read: analyze estimates the "
                       "camera's motion from the images, motion.compensate)")
        return lines
    src = open_source(path)
    first = next(iter(src), None)
    if first is None:
        raise InputError(path, "no frame decodes")
    h, w = first.image.shape[:2]
    # A MOT sequence is a folder with seqinfo.ini or gt/gt.txt, its frames in img1/ (or, in some
    # copies, a video beside seqinfo.ini).
    folder = Path(path)
    mot = folder.is_dir() and ((folder / "seqinfo.ini").is_file() or (folder / "gt" / "gt.txt").is_file())
    prefix = f"{path}: MOT sequence, " if mot else f"{src.path}: "
    if src.kind == "video":
        from groupleader.io.sources import count_frames

        # The container's count is an estimate that a file cut short still claims: decode to know.
        header, count = src.total_frames, count_frames(src.path)
        duration = f"{count / src.fps:.2f} s" if count else "unknown"
        note = ""
        if header and header != count:
            note = f" (the header says {header}" + ("; the file is cut short)" if count < header else ")")
        lines.append(f"{prefix}{'video ' + src.path.name + ', ' if mot else 'video, '}{count} frames{note}, "
                   f"{w}x{h}, {src.fps:.3f} fps, duration {duration}")
    else:
        where = f"images in {src.path.name}/, " if mot else "image folder, "
        rate = "" if (folder / "seqinfo.ini").is_file() else " (assumed: no seqinfo.ini gives one)"
        lines.append(f"{prefix}{where}{src.total_frames} images, {w}x{h} (first image), {src.fps:.3f} fps{rate}")
    return lines
