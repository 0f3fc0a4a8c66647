"""GUI frame time: 30 s of the simulator streaming at 50 Hz into the Fly view with every live plot drawing.

Prints the p95 (and p50, p99, max) interval between animation frames, the GUI's own work per frame,
and the page's main-thread busy fraction, in Debian's headless chromium against a real `airship-gs serve`.
Busy is the CPU time of the renderer's main thread (Linux per-thread accounting, /proc/PID/task/PID/stat)
over wall time; Chrome's own TaskDuration (DevTools Performance domain) is printed beside it, but that
is wall time spent in tasks and so counts time the thread waited for a core on a loaded machine. The
load average is printed too: on a busy 2-core machine the frame intervals stretch with it.
Targets (issue 5 sec 3): p95 frame time under 20 ms, main thread busy under 25 % of one core.

    .venv/bin/python bench/gui_frame_time.py [--seconds 30]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.gui_harness import GuiServer, launch_chromium  # noqa: E402

# a second rAF loop of its own, so frame intervals are measured independently of the GUI's loop
FRAME_PROBE = """
window.__frameTimes = [];
const probe = (t) => { window.__frameTimes.push(t); requestAnimationFrame(probe); };
requestAnimationFrame(probe);
"""


def _ancestors(pid: int) -> set[int]:
    out = set()
    while pid > 1:
        try:
            stat = Path(f"/proc/{pid}/stat").read_text()
        except OSError:
            break
        pid = int(stat.rsplit(")", 1)[1].split()[1])
        out.add(pid)
    return out


def our_renderers() -> list[int]:
    """Chromium renderer processes started (through Playwright's driver) by this process."""
    pids = []
    for cmdline in Path("/proc").glob("[0-9]*/cmdline"):
        try:
            if b"--type=renderer" not in cmdline.read_bytes():
                continue
        except OSError:
            continue
        pid = int(cmdline.parent.name)
        if os.getpid() in _ancestors(pid):
            pids.append(pid)
    return pids


def main_thread_cpu_s(pid: int) -> float:
    """CPU time (user + system) of a process's main thread, s."""
    fields = Path(f"/proc/{pid}/task/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def percentiles(values: np.ndarray) -> str:
    p50, p95, p99 = np.percentile(values, [50, 95, 99])
    return f"p50 {p50:6.2f} ms  p95 {p95:6.2f} ms  p99 {p99:6.2f} ms  max {values.max():6.2f} ms"


def measure(seconds: float) -> dict[str, float]:
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory() as tmp, GuiServer(Path(tmp)) as server, sync_playwright() as pw:
        server.start_sim()
        server.call("PUT", "/api/session/mode", json={"mode": "closed_loop"}).raise_for_status()
        browser = launch_chromium(pw)
        context = browser.new_context(viewport={"width": 1600, "height": 1000})
        page = context.new_page()
        page.add_init_script(f"localStorage.setItem('airship-gs.token', {server.token!r});"
                             "localStorage.setItem('airship-gs.token-asked', '1');" + FRAME_PROBE)
        page.goto(server.url + "/")
        page.wait_for_function("document.getElementById('link-status').textContent === 'link ok'", timeout=60000)
        page.wait_for_timeout(2000)   # let the plots fill a little and the JIT warm up
        cdp = context.new_cdp_session(page)
        cdp.send("Performance.enable")

        def metrics() -> dict[str, float]:
            return {m["name"]: m["value"] for m in cdp.send("Performance.getMetrics")["metrics"]}

        renderers = our_renderers()
        m0 = metrics()
        c0, w0 = [main_thread_cpu_s(p) for p in renderers], time.monotonic()
        n0 = page.evaluate("[window.__frameTimes.length, window.airshipGs.frameStats.frames]")
        s0 = page.evaluate("window.airshipGs.samples.version")
        r0 = page.evaluate("window.airshipGs.plots.redraws")
        page.wait_for_timeout(seconds * 1000)
        m1 = metrics()
        cpu = max((main_thread_cpu_s(p) - c for p, c in zip(renderers, c0)), default=float("nan"))
        cpu_wall = time.monotonic() - w0
        times = np.array(page.evaluate(f"window.__frameTimes.slice({n0[0]})"))
        frames = page.evaluate("window.airshipGs.frameStats.frames") - n0[1]
        ring = np.array(page.evaluate("Array.from(window.airshipGs.frameStats.work)"))
        work = ring[: min(frames, ring.size)] if frames < ring.size else ring
        samples = page.evaluate("window.airshipGs.samples.version") - s0
        redraws = page.evaluate("window.airshipGs.plots.redraws") - r0
        points = page.evaluate("window.airshipGs.plots.plots.reduce((n, p) => n + p.plot.data[0].length * (p.plot.data.length - 1), 0)")
        browser.close()

    wall = m1["Timestamp"] - m0["Timestamp"]
    intervals = np.diff(times)
    return {
        "wall_s": wall, "frames": len(intervals), "samples": samples, "points": points, "redraws": redraws,
        "interval": intervals, "work": work,
        "busy": cpu / cpu_wall,
        "task": (m1["TaskDuration"] - m0["TaskDuration"]) / wall,
        "load": os.getloadavg()[0],
        "script": (m1["ScriptDuration"] - m0["ScriptDuration"]) / wall,
        "layout": (m1["LayoutDuration"] + m1["RecalcStyleDuration"] - m0["LayoutDuration"] - m0["RecalcStyleDuration"]) / wall,
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=30.0)
    args = parser.parse_args()
    r = measure(args.seconds)
    p95 = float(np.percentile(r["interval"], 95))
    print(f"GUI frame time, headless chromium, {r['wall_s']:.1f} s, simulator at 50 Hz into the Fly view")
    print(f"  samples received      {r['samples']} ({r['samples'] / r['wall_s']:.1f} per s); {r['points']} points on the plots")
    print(f"  animation frames      {r['frames']} ({r['frames'] / r['wall_s']:.1f} per s); "
          f"{r['redraws'] / r['wall_s']:.1f} plot redraws per s (6 plots)")
    print(f"  frame interval        {percentiles(r['interval'])}")
    print(f"  GUI work per frame    {percentiles(r['work'])}")
    print(f"  main thread busy      {100 * r['busy']:.1f} % of one core (CPU time of the renderer main thread)")
    print(f"  Chrome TaskDuration   {100 * r['task']:.1f} % of wall time (script {100 * r['script']:.1f} %, "
          f"style+layout {100 * r['layout']:.1f} %)")
    print(f"  load average (1 min)  {r['load']:.2f} on {os.cpu_count()} cores")
    ok = p95 < 20.0 and r["busy"] < 0.25
    print(f"  targets p95 < 20 ms and busy < 25 %: {'met' if ok else 'NOT met'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
