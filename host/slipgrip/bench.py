"""``slipgrip bench``: cost of the C core per call, through cffi and in a pure C loop, and instruction counts.

All timings are medians over repetitions (this machine may be shared and noisy). Instruction counts come
from tools/measure_instructions.py in a source checkout (callgrind on the host, QEMU icount on a
Cortex-M4F); they are exact-ish and repeatable, unlike times.
"""
from __future__ import annotations

import json
import pathlib
import statistics
import subprocess
import sys
import time
from typing import Callable

import numpy as np

from slipgrip._core import lib
from slipgrip.core import FOC, ForcePI, VelocityFusion

def _median_ns(fn: Callable[[int], None], calls: int, repeats: int) -> float:
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter_ns()
        fn(calls)
        samples.append((time.perf_counter_ns() - t0) / calls)
    return statistics.median(samples)


def _median_c(fn: Callable[[], float], repeats: int) -> float:
    samples = [fn() for _ in range(repeats)]
    if min(samples) < 0:
        raise RuntimeError("a C benchmark loop reported a failed call")
    return statistics.median(samples)


def time_core(quick: bool = False) -> dict[str, float]:
    """ns per call for force_pi, fusion and foc, through cffi and inside C."""
    calls, repeats = (2_000, 3) if quick else (20_000, 7)
    pi = ForcePI()
    fusion = VelocityFusion()
    foc = FOC(zero_offset=0.3)
    chips = np.array([[0.011, -0.004], [-0.013, 0.006], [0.009, 0.012]])

    def loop_pi(n: int) -> None:
        for i in range(n):
            pi.step(25.0, 5.0 + (i & 63) * 0.25)

    def loop_fusion(n: int) -> None:
        for _ in range(n):
            fusion.fuse(chips)

    def loop_foc(n: int) -> None:
        for i in range(n):
            foc.step((i & 4095) * (6.2831853 / 4096), 6.0)

    c_calls = calls * 50
    return {
        "core.force_pi.ns_cffi": _median_ns(loop_pi, calls, repeats),
        "core.force_pi.ns_c": _median_c(lambda: lib.sg_bench_force_pi_ns(c_calls), repeats),
        "core.fusion.ns_cffi": _median_ns(loop_fusion, calls, repeats),
        "core.fusion.ns_c": _median_c(lambda: lib.sg_bench_fusion_ns(c_calls, 0), repeats),
        "core.fusion_reject.ns_c": _median_c(lambda: lib.sg_bench_fusion_ns(c_calls, 1), repeats),
        "core.foc.ns_cffi": _median_ns(loop_foc, calls, repeats),
        "core.foc.ns_c": _median_c(lambda: lib.sg_bench_foc_ns(c_calls), repeats),
    }


def source_root() -> pathlib.Path | None:
    """The repository checkout this package runs from (editable install), if any."""
    root = pathlib.Path(__file__).resolve().parents[2]
    return root if (root / "tools" / "measure_instructions.py").is_file() else None


def run_tool(script: str) -> tuple[dict[str, float], list[str], bool]:
    """Runs tools/<script> --json from the checkout: its metrics, its budget/skip/failure lines, and
    whether it passed (the tools own their budgets)."""
    root = source_root()
    if root is None:
        return {}, [f"{script} needs a source checkout"], True
    proc = subprocess.run([sys.executable, str(root / "tools" / script), "--json"], cwd=root,
                          capture_output=True, text=True)
    try:
        counts = {k: float(v) for k, v in json.loads(proc.stdout or "{}").items()}
    except json.JSONDecodeError:
        counts = {}
    lines = [ln for ln in proc.stderr.splitlines() if ln.startswith(("budget", "skipped", "FAIL", "measure_"))]
    return counts, lines, proc.returncode == 0


#: Real-time goal of the virtual velocity sensor: host-side period error at 120 Hz, p99, ms.
VELSENSE_PERIOD_P99_MS = 1.0


def velsense_period(seconds: float = 3.0, runs: int = 3) -> tuple[dict[str, float], list[str], bool]:
    """Arrival-period error of VELSENSE_TELEMETRY from a virtual device over its pty, stamped on arrival by
    the host servo's C thread (as the session sees windows): the median over `runs` runs of each run's
    median and p99."""
    from slipgrip.control.servo import Servo, ServoConfig, open_raw
    from slipgrip.sim.virtual import VirtualDevice

    medians, p99s = [], []
    for _ in range(runs):
        with VirtualDevice("velsense") as vd:
            servo = Servo(ServoConfig(priority=0, lock_memory=False))
            servo.start(velsense_fds=(open_raw(vd.port), -1))
            try:
                time.sleep(seconds)
                arrivals = [w.arrival for w in servo.windows(0)]
            finally:
                servo.stop()
        err = np.abs(np.diff(np.array(arrivals[5:])) - 1.0 / 120.0) * 1e3
        medians.append(float(np.median(err)))
        p99s.append(float(np.percentile(err, 99)))
    p99 = statistics.median(p99s)
    ok = p99 <= VELSENSE_PERIOD_P99_MS
    return ({"fw.velsense.period_error_median_ms": statistics.median(medians),
             "fw.velsense.period_error_p99_ms": p99},
            [f"budget fw.velsense.period_error_p99_ms: {p99:.3f} <= {VELSENSE_PERIOD_P99_MS} "
             f"{'OK' if ok else 'EXCEEDED'} (median of {runs} runs: {', '.join(f'{x:.2f}' for x in p99s)})"], ok)


def simulation_speed(quick: bool = False) -> tuple[dict[str, float], list[str], bool]:
    """Real-time factors: the plant alone (drive, fingers, planar object with friction, F/T; firmware
    stalled) and the closed loop (firmware in the plant + the host force loop in lockstep, a step-response
    trial)."""
    from slipgrip.experiments import step_response
    from slipgrip.sim.plant import GripperPlant

    seconds = 2.0 if quick else 10.0
    samples = []
    for _ in range(3):
        plant = GripperPlant()
        plant.set_object("wood")  # planar object with LuGre friction at both pads, on the plant's step
        plant.c.board.stalled = 1
        t0 = time.perf_counter()
        plant.run(int(seconds * 1e6))
        samples.append(seconds / (time.perf_counter() - t0))
    plant_rtf = statistics.median(samples)
    plants = step_response.AlignedPlants()
    samples = []
    for i in range(3 if quick else 7):
        t0 = time.perf_counter()
        trial = step_response.run_trial(plants, "wood", i + 1)
        samples.append(trial.sim_seconds / (time.perf_counter() - t0))
    loop_rtf = statistics.median(samples)
    ok = plant_rtf >= 300 and loop_rtf >= 25
    return ({"sim.plant_realtime_factor": plant_rtf, "sim.closed_loop_realtime_factor": loop_rtf},
            [f"budget sim.plant_realtime_factor: {plant_rtf:.0f} >= 300 {'OK' if plant_rtf >= 300 else 'EXCEEDED'}",
             f"budget sim.closed_loop_realtime_factor: {loop_rtf:.0f} >= 25 {'OK' if loop_rtf >= 25 else 'EXCEEDED'}"],
            ok)


#: Goal of the real-time grasp-force loop: |period error| p99, µs, from the C servo's own tick stamps
LOOP_JITTER_P99_US = 100.0


def _busy_core():
    """stress-ng keeping one core busy (the loaded figure; .ci/run installs it, Debian package stress-ng)."""
    import shutil
    import subprocess
    if shutil.which("stress-ng") is None:
        raise RuntimeError("the loaded jitter figure needs stress-ng (apt-get install stress-ng)")
    # its own process group: stress-ng's worker is a child, stopped with it by _stop_busy
    return subprocess.Popen(["stress-ng", "--cpu", "1", "--quiet"], stdout=subprocess.DEVNULL,
                            start_new_session=True)


def _stop_busy(proc) -> None:
    import os
    import signal
    os.killpg(proc.pid, signal.SIGTERM)
    proc.wait()


def loop_jitter(seconds: float = 4.0, runs: int = 3) -> tuple[dict[str, float], list[str], bool]:
    """Period error of the host servo's grasp-force loop (C thread) at 500 Hz and 1 kHz, from its own tick
    stamps, against the virtual plant served by another process (gripper pty, two Net F/T, two velocity
    sensors), grasping at 5 N; and at 1 kHz again with one core kept busy by a third process. Each figure is
    the median over `runs` sessions of `seconds` each (one hiccup of the shared virtual machine should not
    decide it); the worst session's p99 and the largest error are reported beside it."""
    from slipgrip.session import Gripper, SessionConfig
    from slipgrip.sim.virtual import ServedPlant

    out: dict[str, float] = {}
    lines = []
    with ServedPlant(seconds=12 * runs * seconds + 60) as served:
        for period, label, loaded in ((0.002, "500hz", False), (0.001, "1khz", False), (0.001, "1khz_loaded", True)):
            p50s, p99s, worst, late = [], [], 0.0, 0
            busy = _busy_core() if loaded else None
            try:
                for _ in range(runs):
                    with Gripper.open(served.gripper, served.ft, served.velsense,
                                      config=SessionConfig(period=period, on_exit="release")) as g:
                        g.grasp(5.0)
                        first = len(g.state.log)
                        g.run(seconds)
                        ticks = np.array([row[0] for row in g.state.log[first:]])
                        out["loop.realtime_priority"] = float(g.rt.realtime_priority)
                        late += int(g.servo.snapshot().late_ticks)
                    err = np.abs(np.diff(ticks) - period) * 1e6
                    p50s.append(float(np.median(err)))
                    p99s.append(float(np.percentile(err, 99)))
                    worst = max(worst, float(err.max()))
            finally:
                if busy is not None:
                    _stop_busy(busy)
            p99 = statistics.median(p99s)
            out[f"loop.jitter_p50_us_{label}"] = statistics.median(p50s)
            out[f"loop.jitter_p99_us_{label}"] = p99
            out[f"loop.jitter_p99_worst_us_{label}"] = max(p99s)
            out[f"loop.jitter_max_us_{label}"] = worst
            out[f"loop.ticks_late_{label}"] = float(late)
            lines.append(f"goal loop.jitter_p99_us_{label}: {p99:.0f} <= {LOOP_JITTER_P99_US:.0f} "
                         f"{'OK' if p99 <= LOOP_JITTER_P99_US else 'MISSED'} (median of {runs} runs: "
                         f"{', '.join(f'{x:.0f}' for x in p99s)}; SCHED_FIFO "
                         f"{'on' if out['loop.realtime_priority'] else 'not permitted'})")
    return out, lines, True


def run_benchmarks(json_path: str | None = None, quick: bool = False, instructions: bool = True) -> int:
    metrics = time_core(quick)
    lines: list[str] = []
    passed = True
    parts = [lambda: velsense_period(1.0 if quick else 2.0), lambda: simulation_speed(quick),
             lambda: loop_jitter(1.0, 1) if quick else loop_jitter()]
    if instructions:
        parts += [lambda: run_tool("measure_instructions.py"), lambda: run_tool("measure_memory.py")]
    for part in parts:
        counts, notes, ok = part()
        metrics.update(counts)
        lines += notes
        passed &= ok
    metrics["core.force_pi.cffi_overhead_ratio"] = metrics["core.force_pi.ns_cffi"] / metrics["core.force_pi.ns_c"]
    width = max(map(len, metrics))
    for name in sorted(metrics):
        print(f"{name:<{width}}  {metrics[name]:12.1f}")
    for line in lines:
        print(line)
    if json_path:
        pathlib.Path(json_path).parent.mkdir(parents=True, exist_ok=True)
        pathlib.Path(json_path).write_text(json.dumps(metrics, indent=2, sort_keys=True) + "\n")
        print(f"wrote {json_path}")
    return 0 if passed else 1
