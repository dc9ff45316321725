"""Guards around a run folder: one process owns it at a time, and no output overwrites an input.

The lock is ``.<run folder name>.groupleader.lock`` beside the run folder, holding the owner's pid, host and start time
(JSON). It is held with ``flock``, which the kernel drops when the owner dies however it dies
(``kill -9`` included), so a lock file left by a dead process is stale by construction and is
taken over; for a file system without ``flock`` the recorded pid is checked instead (a pid
that no longer exists on this host is stale). A second live run stops at once with one line
naming the folder and the owner's pid, before writing anything.
"""

from __future__ import annotations

import errno
import json
import os
import socket
import time
from collections.abc import Iterable
from pathlib import Path

from groupleader.core.errors import InputError

LOCK_NAME = ".groupleader.lock"

try:
    import fcntl
except ImportError:  # pragma: no cover - not on Linux/macOS
    fcntl = None  # type: ignore[assignment]


def check_outputs(inputs: Iterable[Path], outputs: Iterable[tuple[str, Path]]) -> None:
    """InputError when an output path is an input file (the same file, also through a symlink, a
    hard link or ``..``). ``outputs``: (what, path) pairs, ``what`` as the user named it."""
    seen: dict[tuple[int, int], Path] = {}
    for path in inputs:
        try:
            st = os.stat(path)
        except OSError:
            continue
        seen[(st.st_dev, st.st_ino)] = Path(path)
    for what, path in outputs:
        # As given (stat follows symlinks: a link to an input is that input), and with ``..``
        # collapsed: ``missing/../log.mcap`` does not resolve today, but the writer creates
        # ``missing/`` and then writes over ``log.mcap``.
        for candidate in (path, os.path.normpath(os.path.abspath(path))):
            try:
                st = os.stat(candidate)
            except OSError:
                continue  # not there yet, so it cannot be an input
            source = seen.get((st.st_dev, st.st_ino))
            if source is not None:
                raise InputError(path, f"{what} would overwrite the input {source}; choose another output path")


def check_not_inside(inputs: Iterable[Path], folder: Path, *, keep: Iterable[str] = ()) -> None:
    """InputError when an input file lies inside run folder ``folder``: a finished run replaces
    the folder whole, so anything in it would be deleted. ``keep``: entries of the folder that
    the new run carries over (inputs there are safe)."""
    root = Path(os.path.realpath(folder))
    kept = [root / name for name in keep]
    for path in inputs:
        real = Path(os.path.realpath(path))
        if real.is_relative_to(root) and not any(real.is_relative_to(k) for k in kept):
            raise InputError(path, f"--out {folder} would overwrite the input {real.relative_to(root)}: a run "
                                   "replaces its folder whole; choose another --out")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # exists, owned by someone else
        return True
    return True


def _read_owner(path: Path) -> dict:
    try:
        data = json.loads(path.read_text(encoding="utf-8") or "{}")
        return data if isinstance(data, dict) else {}
    except (OSError, ValueError):
        return {}


def lock_path(folder: Path) -> Path:
    """The lock of run folder ``folder``: beside it, not in it, because a finished run replaces
    the folder whole (:class:`groupleader.io.outputs.RunWriter`) while its owner still holds the lock."""
    folder = Path(folder)
    return folder.parent / f".{folder.name}{LOCK_NAME}"


class RunLock:
    """Exclusive ownership of a run folder for the life of one ``analyze`` (a context manager).

    ``taken_over``: the owner record of a stale lock that was replaced (None when there was none).
    """

    def __init__(self, folder: Path, *, wait: float = 0.0):
        self.folder = Path(folder)
        self.wait = wait  # seconds to wait for a live owner to finish before giving up
        self.path = lock_path(self.folder)
        self.taken_over: dict | None = None
        self._fd: int | None = None

    def _busy(self, owner: dict) -> InputError:
        pid = owner.get("pid", "?")
        host = owner.get("host", "?")
        return InputError(self.folder, f"run folder is in use by another groupleader run (pid {pid} on {host}, "
                                       f"since {owner.get('started', '?')}); wait for it to finish or choose "
                                       "another --out")

    def acquire(self) -> RunLock:
        deadline = time.monotonic() + self.wait
        while True:
            try:
                return self._acquire()
            except InputError:
                if time.monotonic() >= deadline:
                    raise
                time.sleep(0.2)

    def _acquire(self) -> RunLock:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        host = socket.gethostname()
        for _ in range(20):
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            locked = False
            if fcntl is not None:
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                    locked = True
                except OSError as exc:
                    if exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                        os.close(fd)
                        raise self._busy(_read_owner(self.path)) from None
                    # ENOLCK etc.: no flock here; fall back to the recorded pid below
            try:
                if os.fstat(fd).st_ino != os.stat(self.path).st_ino:
                    os.close(fd)  # the owner released (unlinked) it meanwhile: try the new file
                    continue
            except FileNotFoundError:
                os.close(fd)
                continue
            owner = _read_owner(self.path)
            if owner.get("pid") and owner.get("pid") != os.getpid():
                stale = locked or (owner.get("host") == host and not _alive(int(owner["pid"])))
                if not stale:
                    os.close(fd)
                    raise self._busy(owner)
                self.taken_over = owner
            record = json.dumps({"pid": os.getpid(), "host": host,
                                 "started": time.strftime("%Y-%m-%dT%H:%M:%S%z")}).encode()
            os.ftruncate(fd, 0)
            os.pwrite(fd, record + b"\n", 0)
            self._fd = fd
            return self
        raise InputError(self.folder, "could not take the run folder's lock (it keeps changing hands)")

    def release(self) -> None:
        if self._fd is None:
            return
        # Unlink while still holding it: a waiter that opened the old file sees another inode.
        try:
            self.path.unlink(missing_ok=True)
        except OSError:
            pass
        os.close(self._fd)
        self._fd = None

    def __enter__(self) -> RunLock:
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()


def refuse_existing_run(out) -> None:
    """A folder holding anything is not silently replaced: one line saying what is there."""
    from groupleader.io.provenance import describe_run, read_params

    if out.is_dir() and any(out.iterdir()):
        try:
            meta = read_params(out)
        except InputError:
            meta = None
        held = f"holds a run ({describe_run(meta)})" if meta else "is not empty"
        if meta and meta.get("partial"):
            # after Ctrl-C or a failure the user's next step is this same command: say what stopped
            done, total = meta.get("frames_processed"), meta.get("total_frames")
            of = f" of {total}" if isinstance(total, int) and total else ""
            why = meta.get("error") or "stopped early"
            held = (f"holds a partial run ({describe_run(meta)}; {done}{of} frames, stopped: "
                    f"{'interrupted' if why == 'KeyboardInterrupt' else why})")
        raise InputError(out, f"{held}; pass --overwrite to replace it, or choose another --out")


def run_stamp(out) -> tuple | None:
    """What identifies the params.json in ``out`` now (a run that fails replaces it)."""
    try:
        st = (out / "params.json").stat()
    except OSError:
        return None
    return st.st_ino, st.st_mtime_ns


def kept_after_failure(out, before: tuple | None) -> str | None:
    """After a failed analyze: where the frames it computed went, when this run wrote them."""
    if run_stamp(out) in (None, before):
        return None
    try:
        meta = json.loads((out / "params.json").read_text())
    except (OSError, ValueError):
        return None
    done = meta.get("frames_processed")
    if not meta.get("partial") or not isinstance(done, int):
        return None
    return f"{done} frame{'' if done == 1 else 's'} kept in {out}, marked partial in its params.json"


def empty_run_note(out: Path, frames: int, params) -> str | None:
    """A note for a finished run without a single person box: its empty tables would otherwise
    look like a failure. ``params``: the run's AnalyzeParams."""
    with open(out / "detections.csv") as fh:
        if sum(1 for _ in fh) > 1:
            return None
    from groupleader.track.tracking import tracker_kind

    why = ""
    if tracker_kind(params.matching, params.roles.mode) == "kalman" and frames < params.tracking.n_init:
        why = (f"; the person tracker shows a person only once seen on {params.tracking.n_init} frames "
               "(tracking.n_init)")
    where = "its one frame" if frames == 1 else f"any of its {frames} frames"
    return f"note: the run has no person box on {where}, so no roles, groups or leader{why}"


def default_run_dir(name: str, params, mode: str | None = None) -> Path:
    """``runs/<name>-<role logic>-<parameter hash>``: runs of other settings never share it.
    ``params``: an AnalyzeParams, or what params.json records as ``params`` with the role logic
    ``mode`` given."""
    from pathlib import Path

    from groupleader.io.provenance import params_hash

    return Path("runs") / f"{name}-{mode or params.roles.mode}-{params_hash(params)}"
