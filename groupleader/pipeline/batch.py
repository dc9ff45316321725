"""Many videos at once: ``groupleader batch MANIFEST`` (ours, not in the paper).

Every video of a dataset manifest (the format of ``datasets/real.toml``, read by
:func:`groupleader.evaluation.manifest.read_manifest`) is analysed into ``OUT/<video name>/``,
on worker processes of this machine (``workers``) or as one task per video on a Dask distributed
cluster (``dask`` = scheduler address), then everything is scored into the same report as
``groupleader evaluate --manifest``.

Resumable: a video whose run folder is finished (``params.json`` present, not ``"partial"``, and
made with the same parameters; :func:`groupleader.pipeline.runner.can_reuse`) is skipped; an
interrupted one is redone from its first frame. Each video is analysed exactly as ``analyze``
would, by one process, so the run folders are byte-identical to a serial run's whatever the
number of workers. On a cluster the workers read the sources and write the run folders by the
same paths, so those must be on a file system every worker shares.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path

from groupleader.core.errors import InputError, ProcessingError
from groupleader.evaluation.manifest import Manifest, VideoSpec, read_manifest
from groupleader.evaluation.metrics import VideoEvaluation
from groupleader.evaluation.params import EvalParams
from groupleader.pipeline.params import AnalyzeParams
from groupleader.pipeline.runner import can_reuse, default_runs_dir, evaluate_video, manifest_params, run_params
from groupleader.pipeline.video import Terminated, sigterm_as_exception


@dataclass(frozen=True)
class Job:
    """One video to analyse: where from, into which folder, with which parameters."""

    name: str
    source: str
    out_dir: str
    params: AnalyzeParams
    start: int = 1
    end: int | None = None


@dataclass
class BatchResult:
    """What :func:`run_batch` did: the evaluations (manifest order) and which videos it ran."""

    evaluations: list[VideoEvaluation]
    analysed: list[str]
    skipped: list[str]
    seconds: float


def analyze_job(job: Job, *, opencv_threads: int | None = None) -> str:
    """Run analyze for one job (in a worker process or a Dask task); returns the run folder.

    ``opencv_threads`` caps OpenCV's own thread pool, and the HOG pyramid's threads sized from
    it, so N workers on N cores do not fight over them. With the default grouping it changes no
    result: the pyramid is scored level by level and gives the same windows and weights bit for
    bit whatever the thread count or the machine's load, only in another order, which people.py
    sorts before NMS (``tests/test_contention.py`` compares the tables of a busy 8-thread run
    with a quiet 1-thread run). Not so with ``hog.use_meanshift_grouping``, left to OpenCV's
    ``detectMultiScale``: on several threads it may pair a window with another's weight, and its
    mean shift sums the hits in the order its threads deliver them, so a score can differ in its
    7th significant digit (and, should that cross a rounding edge, in the 4 decimals of
    detections.csv).
    """
    if opencv_threads is not None:
        import cv2

        cv2.setNumThreads(opencv_threads)
    from groupleader.pipeline.video import analyze

    # A killed batch's workers stop within a second or two (see _watch_parent); a rerun started
    # at once waits for them to let go of their run folders rather than failing on the lock.
    analyze(job.source, out_dir=Path(job.out_dir), params=job.params, render_video=False, progress=False,
            start=job.start, end=job.end, lock_wait=LOCK_WAIT)
    return job.out_dir


#: Seconds a batch job waits for a run folder locked by another process (a dying worker).
LOCK_WAIT = 15.0
#: Seconds between a worker's checks that its batch process is still alive.
PARENT_POLL = 0.5


def _watch_parent(parent: int) -> None:
    """Worker initializer: end this worker when the batch process that started it dies, even by
    ``kill -9`` (which no handler sees). A thread polls the parent pid; once this process has
    been re-parented it raises SIGTERM here, so the run in progress closes its folder as
    partial (``pipeline.sigterm_as_exception``), and exits outright if that has not ended it."""
    import signal
    import threading

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(PARENT_POLL)
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(10.0)
        os._exit(1)

    threading.Thread(target=watch, name="groupleader-parent-watch", daemon=True).start()


def plan(manifest: Manifest, out_root: Path, *, roles_mode: str | None = None,
         preset: dict | None = None) -> list[Job]:
    """One Job per manifest video, in manifest order; bad overrides are an InputError."""
    jobs = []
    for video in manifest.videos:
        params = run_params(video, roles_mode=roles_mode, where=manifest.path, preset=preset)
        jobs.append(Job(video.name, str(video.source), str(out_root / video.name), params, video.start, video.end))
    return jobs


def _run_local(jobs: list[Job], workers: int, log: Callable[[str], None]) -> list[str]:
    """Jobs on ``workers`` processes (1: in this process); returns the failed jobs (name, error)."""
    failed = []
    if workers <= 1:
        for job in jobs:
            began = time.perf_counter()
            try:
                analyze_job(job)
            except (Exception, KeyboardInterrupt) as exc:
                if isinstance(exc, KeyboardInterrupt):
                    raise
                failed.append((job.name, exc))
                log(f"{job.name}: failed: {exc}")
                continue
            log(f"{job.name}: analysed in {time.perf_counter() - began:.1f} s")
        return failed
    threads = max(1, (os.cpu_count() or 1) // workers)
    # spawn, not fork: the parent may hold threads (OpenCV's pool, a decode thread) that fork copies badly.
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn"),
                               initializer=_watch_parent, initargs=(os.getpid(),))
    try:
        began = time.perf_counter()
        futures = {pool.submit(analyze_job, job, opencv_threads=threads): job for job in jobs}
        failed = _collect(futures, as_completed(futures), log,
                          lambda: f"analysed ({time.perf_counter() - began:.1f} s since start)")
    except (KeyboardInterrupt, Terminated):
        # The workers must not outlive us and race a rerun: SIGTERM makes each close its run
        # folder as partial (see pipeline.sigterm_as_exception), so the rerun redoes it.
        for process in list(getattr(pool, "_processes", {}).values()):
            if process.is_alive():
                process.terminate()
        pool.shutdown(wait=True, cancel_futures=True)
        raise
    pool.shutdown(wait=True)
    return failed


def _collect(futures: dict, completed, log: Callable[[str], None], done: Callable[[], str]) -> list[str]:
    """Wait for ``futures`` (future -> Job) in ``completed`` order; returns the failed jobs (name,
    error). A failing video does not stop the others: it is logged and redone on the next run."""
    failed = []
    for future in completed:
        job = futures[future]
        try:
            future.result()
        except Exception as exc:
            failed.append((job.name, exc))
            log(f"{job.name}: failed: {exc}")
            continue
        log(f"{job.name}: {done()}")
    return failed


def _run_dask(jobs: list[Job], address: str, log: Callable[[str], None]) -> list[str]:
    """One Dask task per job on the cluster at ``address``; returns the failed jobs (name, error)."""
    try:
        from distributed import Client
        from distributed import as_completed as dask_completed
    except ImportError:
        raise InputError(address, "--dask needs the dask extra: pip install 'groupleader[dask]'") from None
    try:
        client = Client(address, timeout="10s")
    except (OSError, TimeoutError) as exc:
        raise InputError(address, f"cannot reach the Dask scheduler ({exc})") from None
    try:
        # pure=False: a task is a side effect (a run folder), never to be deduplicated or cached.
        futures = {client.submit(analyze_job, job, key=f"groupleader-analyze-{k}-{job.name}", pure=False): job
                   for k, job in enumerate(jobs)}
        failed = _collect(futures, dask_completed(list(futures)), log, lambda: "analysed on the cluster")
    finally:
        client.close()
    return failed


def _failure(failed: list[tuple[str, BaseException]], todo: int, manifest: Path) -> Exception:
    """One line for the videos that failed, with the first one's reason (``-q`` hides the log).
    When every video failed on its input (a missing source) no run folder was started: exit 2 and
    no word of partial folders."""
    names = ", ".join(name for name, _ in failed)
    first = str(failed[0][1]) if len(failed) == 1 else f"first {failed[0][0]}: {failed[0][1]}"
    if all(isinstance(exc, InputError) for _, exc in failed):
        return InputError(manifest, f"{len(failed)} of {todo} videos could not be analysed: {names} ({first})")
    return ProcessingError(f"{len(failed)} of {todo} videos failed: {names} ({first}); the run folders of "
                           "those that started are marked partial; run batch again to redo them")


def run_batch(manifest: str | Path | Manifest, *, out_dir: Path | None = None, workers: int = 1,
              dask: str | None = None, roles_mode: str | None = None, sampling_rate: int | None = None,
              params: EvalParams = EvalParams(), log: Callable[[str], None] | None = None,
              preset: dict | None = None, allow_partial: bool = False) -> BatchResult:
    """Analyse every video of ``manifest`` not finished yet, then score them all.

    ``workers``: processes on this machine (1 = serially, in this process). ``dask``: a Dask
    scheduler address (``tcp://host:8786``) instead. Runs go to ``out_dir/<video name>``
    (default ``runs/<manifest name>-<role logic>-<parameter hash>``). A video that fails is
    reported by a ProcessingError after the others have finished; its folder stays marked
    partial and is redone next time.
    """
    log = log or (lambda message: None)
    m = manifest if isinstance(manifest, Manifest) else read_manifest(manifest)
    if workers < 1:
        raise InputError(m.path, f"--workers must be >= 1, got {workers}")
    out_root = Path(out_dir) if out_dir is not None else default_runs_dir(
        m, manifest_params(m, roles_mode=roles_mode, preset=preset))
    began = time.perf_counter()
    jobs = plan(m, out_root, roles_mode=roles_mode, preset=preset)
    todo = [job for job in jobs if not can_reuse(Path(job.out_dir), job.params)]
    skipped = [job.name for job in jobs if job not in todo]
    for name in skipped:
        log(f"{name}: finished earlier, skipped")
    if todo:
        with sigterm_as_exception():
            failed = _run_dask(todo, dask, log) if dask else _run_local(todo, workers, log)
        if failed:
            raise _failure(failed, len(todo), m.path)
    videos: dict[str, VideoSpec] = {v.name: v for v in m.videos}
    evals = [evaluate_video(videos[job.name], Path(job.out_dir), params=params, sampling_rate=sampling_rate,
                            allow_partial=allow_partial, expect_params=job.params)
             for job in jobs]
    return BatchResult(evals, [job.name for job in todo], skipped, time.perf_counter() - began)
