"""Calibration jobs: `flight.identify` run on a stored flight's log off the event loop.

The REST layer checks the request and loads the log (`server.api.calibrate`); a job then runs the
identification in a worker process of its own (`python -m server.runtime.calibrations`, at nice
10), watched by a thread of the server that reads its progress (0..1) and, when it is done, its
result (`Identification.to_dict()`) and the folder its `write` filled (params.json, report.md and
the before/after PNGs), a temporary folder per job. A process, not a thread of the server: there
the identification's Python, numpy and matplotlib held the GIL for tens of ms at a time and the
live session's 50 Hz loop waited for it. Measured with a simulator session flying during a
4-parameter fit of a 120 s log (2 cores, busy with other work too): tick jitter p99 17-19 ms and
max 58-84 ms with the fit in a thread of the server, 3-9 ms and 6-13 ms with it in its own
process (1-3 ms and 1-6 ms with no fit).
One job runs at a time (the identification keeps a core busy; a second would slow both and the
session's loop); the newest `KEEP` finished jobs are kept, older ones and their folders dropped.
"""

from __future__ import annotations

import json
import logging
import os
import queue
import secrets
import shutil
import subprocess
import sys
import tempfile
import threading
import time
import traceback
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

log = logging.getLogger(__name__)
REPO_ROOT = Path(__file__).resolve().parents[2]  # where `server` and `flight` import from
KEEP = 16
NICE = 10
LOG_FILE = "log.npz"  # the columns, handed to the worker process
WATCH_S = 0.2  # how often the watching thread looks whether the server is stopping


class CalibrationBusy(Exception):
    """A calibration is running already (409)."""


@dataclass
class CalibrationJob:
    id: str
    flight_id: int
    fit: list[str]
    preset: str
    t_from: float | None
    t_to: float | None
    folder: Path
    state: str = "running"  # running | done | failed
    progress: float = 0.0
    result: dict[str, Any] | None = None
    error: str | None = None
    plots: list[str] = field(default_factory=list)
    started: float = field(default_factory=time.time)
    elapsed_s: float | None = None

    def status(self) -> dict[str, Any]:
        """GET /api/calibrations/{job}."""
        return {"job": self.id, "flight_id": self.flight_id, "fit": self.fit, "preset": self.preset,
                "from_s": self.t_from, "to_s": self.t_to, "state": self.state,
                "progress": self.progress, "result": self.result, "error": self.error,
                "plots": self.plots, "elapsed_s": self.elapsed_s}


class Calibrations:
    """The server's calibration jobs, by id."""

    def __init__(self) -> None:
        self._jobs: dict[str, CalibrationJob] = {}
        self._lock = threading.Lock()
        self._closing = threading.Event()

    def get(self, job_id: str) -> CalibrationJob | None:
        with self._lock:
            return self._jobs.get(job_id)

    def running(self) -> str | None:
        """Why no job can start now (one is running), or None."""
        with self._lock:
            return self._busy()

    def _busy(self) -> str | None:
        if self._closing.is_set():
            return "the server is stopping"
        job = next((j for j in self._jobs.values() if j.state == "running"), None)
        return None if job is None else (f"calibration {job.id} of flight {job.flight_id} is running: "
                                         f"wait for it to finish")

    def start(self, flight_id: int, columns: Mapping[str, np.ndarray], fit: list[str], preset: str,
              t_from: float | None, t_to: float | None) -> CalibrationJob:
        """Start identifying `fit` (checked keys) of the built-in `preset` from `columns` (a loaded,
        checked log, `flight.identify.load_log`); CalibrationBusy if one is running."""
        with self._lock:
            if busy := self._busy():
                raise CalibrationBusy(busy)
            job = CalibrationJob(secrets.token_hex(8), flight_id, list(fit), preset, t_from, t_to,
                                 Path(tempfile.mkdtemp(prefix="airship-gs-calibration-")))
            self._jobs[job.id] = job
            self._forget_old()
        threading.Thread(target=self._watch, args=(job, dict(columns)), name=f"calibration-{job.id}",
                         daemon=True).start()
        return job

    def _watch(self, job: CalibrationJob, columns: dict[str, np.ndarray]) -> None:
        """Run the job's worker process and follow what it says until it ends."""
        state, error, worker = "failed", None, None
        try:
            np.savez(job.folder / LOG_FILE, **columns)
            request = {"fit": job.fit, "preset": job.preset, "t_from": job.t_from, "t_to": job.t_to}
            worker = subprocess.Popen([sys.executable, "-m", __name__, str(job.folder), json.dumps(request)],
                                      cwd=REPO_ROOT, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, text=True)
            lines: queue.SimpleQueue[str | None] = queue.SimpleQueue()  # its stdout, read by a thread of
            threading.Thread(target=_read_lines, args=(worker.stdout, lines), daemon=True).start()  # its own
            while state != "done" and error is None:
                if self._closing.is_set():
                    error = "the server stopped"
                    break
                try:
                    line = lines.get(timeout=WATCH_S)
                except queue.Empty:
                    continue
                if line is None:  # it ended without a word
                    error = f"the calibration's process ended without a result (exit code {worker.wait()})"
                    break
                message = json.loads(line)
                if "progress" in message:
                    job.progress = max(job.progress, min(1.0, float(message["progress"])))
                elif "done" in message:
                    job.result = message["done"]
                    job.plots = sorted((p.stem for p in job.folder.glob("*.png")), key=lambda n: (n != "before", n))
                    job.progress, state = 1.0, "done"
                else:
                    error = str(message.get("failed", "the calibration failed"))
        except Exception as exc:  # noqa: BLE001 - the job reports it; the server keeps running
            log.exception("calibration %s of flight %s failed", job.id, job.flight_id)
            error = f"{type(exc).__name__}: {exc}"
        finally:
            if worker is not None:
                try:
                    worker.wait(5 if state == "done" else 0.001)
                except subprocess.TimeoutExpired:
                    worker.kill()
                    worker.wait()
            (job.folder / LOG_FILE).unlink(missing_ok=True)
            job.elapsed_s = round(time.time() - job.started, 3)
            job.error, job.state = error, state  # the state last: "done" comes with its result
            if self._closing.is_set():  # stopped while it ran: nobody will ask for its files
                shutil.rmtree(job.folder, ignore_errors=True)

    def _forget_old(self) -> None:
        """Keep the KEEP newest finished jobs (called with the lock held)."""
        finished = [j for j in self._jobs.values() if j.state != "running"]
        for job in finished[:max(0, len(finished) - KEEP)]:
            del self._jobs[job.id]
            shutil.rmtree(job.folder, ignore_errors=True)

    def close(self) -> None:
        """Server stopping: a running job's process is ended (by its watching thread, within
        WATCH_S), every job's folder removed."""
        self._closing.set()
        with self._lock:
            jobs, self._jobs = list(self._jobs.values()), {}
        for job in jobs:
            if job.state != "running":  # a running one removes its own when it stops (`_watch`)
                shutil.rmtree(job.folder, ignore_errors=True)


def _read_lines(stream: Any, lines: queue.SimpleQueue) -> None:
    """Every line of `stream` into `lines`, then None (the end)."""
    try:
        for line in stream:
            lines.put(line)
    finally:
        lines.put(None)


def main(folder: str, request: str) -> int:
    """The worker process (`python -m server.runtime.calibrations FOLDER REQUEST`): identify from
    FOLDER/log.npz as the JSON REQUEST says, write FOLDER, print one JSON line per progress report
    ({"progress": fraction}) and then {"done": the result's dict} or {"failed": one line}."""
    try:
        os.nice(NICE)  # the server's loop goes first when both want a core
    except OSError:
        pass
    from flight.identify import identify
    from flight.outputs import UsageError

    def say(message: dict[str, Any]) -> None:
        print(json.dumps(message), flush=True)

    try:
        args = json.loads(request)
        with np.load(Path(folder) / LOG_FILE) as data:
            columns = {name: data[name] for name in data.files}
        result = identify(columns, args["fit"], preset=args["preset"], t_from=args["t_from"], t_to=args["t_to"],
                          progress=lambda fraction: say({"progress": float(fraction)}))
        result.write(folder)
        say({"done": result.to_dict()})
    except UsageError as exc:  # a log or window it cannot fit: said in one line
        say({"failed": str(exc).splitlines()[0] if str(exc).strip() else "bad input"})
    except Exception as exc:  # noqa: BLE001 - ours: the traceback to the server's log, a line to the job
        traceback.print_exc()
        say({"failed": f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc).strip() else ''}"})
    return 0


if __name__ == "__main__":
    raise SystemExit(main(*sys.argv[1:3]))
