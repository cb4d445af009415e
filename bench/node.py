"""Benchmark of the synthesis node as it runs: separate processes over DDS, large clouds at 10 Hz.

    .venv/bin/python bench/node.py [--minutes 1] [--bodies 1 4 8] [--points 300000] [--rate 10]
                                   [--weights DIR] [--warmup 5] [--param NAME:=VALUE] [--json PATH]

For every body count a ``synthesis_node`` process (the shipped weights unless ``--weights``)
and a cloud publisher process run side by side; this process subscribes like a consumer would.
The publisher sends a procedural room's scan (room seed 0, resampled to ``--points`` points
with 5 mm noise) with a person-sized column of points walking across it, so every cloud
differs, at ``--rate`` Hz, reliable depth 2 (as ``scenario_node`` does), with the shipped Fast
DDS profile.  After ``--warmup`` s, for ``--minutes`` it records

* the output rate and period error from the BodyFrame header stamps of the first body
  (period error = |period - 1 / 30 s|; a period over 1.5 nominal periods counts the ticks it missed);
* the node's tick time (its diagnostics: p50 and p99 over its last 300 ticks, every second;
  the table gives the median of those and the largest p99);
* the time from a cloud's header stamp to the tick that swaps it in (diagnostics
  ``cloud_to_tick_ms_*``; the perception of that tick is built from it) and the node's
  preparation time (receipt to ready, in its worker thread);
* the node's resident memory (VmRSS) every second: growth = the last tenth of the run against
  the first tenth;
* to tell a stall from a long tick: the longest tick (diagnostics ``tick_ms_max``, from the tenth
  second on: the first windows hold the warm-up's ticks), the node's
  garbage-collector passes and their longest pause (``gc_pause_ms_max``), and the five longest
  periods between two bodies;
* to tell a stall of the node from one of the machine: a probe process that does nothing but
  sleep 1 ms and read the clock (at ``SCHED_FIFO`` ``PROBE_PRIORITY`` where allowed, so that no
  process, the node at its ``realtime_priority`` included, delays it) records every wake-up
  later than ``PROBE_LATE_MS`` (the times are printed), with the CPU
  time the hypervisor stole meanwhile (``/proc/stat`` steal, all CPUs); a long period
  (> 1.5 nominal) during which the probe was late too is a stall of the machine, and those in
  which at least half of the probe's lateness was booked as steal are counted apart (a pause of
  the whole virtual machine may book none).  The steal over the whole run is printed beside it.

Every process runs with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and ROS_DOMAIN_ID (when set,
else a random one).  The machine's load average is printed with each run: on a shared machine
the figures move with it.
"""
from __future__ import annotations

import argparse
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))  # run from a source checkout

from _report import emit_json  # noqa: E402  (bench/_report.py)

PROFILE = REPO / "config" / "ros" / "fastdds_shm.xml"
FPS = 30.0
#: A probe wake-up this much later than its 1 ms sleep is late (ms).
PROBE_LATE_MS = 20.0
#: SCHED_FIFO priority of the probe where allowed (above any ``realtime_priority`` given to the node).
PROBE_PRIORITY = 90
#: After a late wake-up the probe waits this long (s) before reading the steal it booked meanwhile.
STEAL_LAG_S = 0.03


def scene_cloud(points: int, seed: int = 0) -> tuple[np.ndarray, tuple[float, float, float]]:
    """A procedural room's scan resampled to ``points`` points, and a start on its floor."""
    from demos_ros.core.synthesis.offline import room_source  # noqa: PLC0415 - heavy, parent only
    src = room_source(seed)
    base = src.cloud_at(0.0)
    rng = np.random.default_rng(seed)
    pts = base[rng.integers(0, len(base), points)] + rng.normal(0, 0.005, (points, 3)).astype(np.float32)
    return pts.astype(np.float32), src.start


# ------------------------------------------------------------------ the cloud publisher process
def publish(cloud_file: str, rate: float, ns: str) -> None:
    import rclpy  # noqa: PLC0415 - child process only
    from rclpy.node import Node  # noqa: PLC0415
    from sensor_msgs.msg import PointCloud2  # noqa: PLC0415
    from std_msgs.msg import Header  # noqa: PLC0415

    from demos_ros.ros import qos  # noqa: PLC0415
    from demos_ros.ros.pointcloud2 import create_cloud  # noqa: PLC0415

    pts = np.load(cloud_file)
    lo, hi = np.percentile(pts[:, :2], 5, axis=0), np.percentile(pts[:, :2], 95, axis=0)
    z0 = float(np.percentile(pts[:, 2], 2))
    rng = np.random.default_rng(1)
    person = np.stack([rng.normal(0, 0.15, 3000), rng.normal(0, 0.15, 3000),
                       z0 + rng.uniform(0, 1.75, 3000)], 1).astype(np.float32)           # (3000, 3) a column
    n = len(pts) - len(person)
    with rclpy.init():
        node = Node("bench_cloud_publisher", namespace=ns)
        pub = node.create_publisher(PointCloud2, "cloud", qos.reliable(depth=2))
        k = [0]

        def tick():
            s = (k[0] / rate / 8.0) % 1.0                                                 # crosses in 8 s
            at = lo + (hi - lo) * np.array([s, 0.5])
            cloud = np.concatenate([pts[:n], person + np.array([at[0], at[1], 0.0], np.float32)])
            pub.publish(create_cloud(Header(frame_id="map", stamp=node.get_clock().now().to_msg()), cloud))
            k[0] += 1
        node.create_timer(1.0 / rate, tick)
        try:
            rclpy.spin(node)
        except KeyboardInterrupt:
            pass


# ------------------------------------------------------------------ the stall probe process
def steal_s() -> float:
    """CPU seconds stolen by the hypervisor since boot, all CPUs (``/proc/stat``)."""
    with open("/proc/stat") as f:
        fields = f.readline().split()
    return int(fields[8]) / os.sysconf("SC_CLK_TCK") if len(fields) > 8 else float("nan")


def probe(out_file: str) -> None:
    """Sleep 1 ms at a time until SIGINT; write (wall time, lateness s, CPU s stolen by the
    hypervisor meanwhile) of every late wake-up to ``out_file``."""
    late: list[tuple[float, float, float]] = []
    stop_flag = [False]
    try:                                                  # above the node's timer: only the machine can delay it
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(PROBE_PRIORITY))
    except (AttributeError, PermissionError):
        pass
    Path(out_file + ".policy").write_text(str(os.sched_getscheduler(0) == getattr(os, "SCHED_FIFO", -1)))
    signal.signal(signal.SIGINT, lambda *_: stop_flag.__setitem__(0, True))
    prev, stolen = time.monotonic(), steal_s()
    while not stop_flag[0]:
        time.sleep(0.001)
        now = time.monotonic()
        if now - prev > PROBE_LATE_MS * 1e-3:
            wall = time.time()
            time.sleep(STEAL_LAG_S)                       # the guest books steal at its next timer tick
            late.append((wall, now - prev, steal_s() - stolen))
            now = time.monotonic()
        prev, stolen = now, steal_s()
    np.save(out_file, np.asarray(late, np.float64).reshape(-1, 3))


def machine_stalls(stamps: np.ndarray, late: np.ndarray) -> tuple[int, int, int]:
    """(long periods, of them those during which the probe woke up late as well, of those the ones
    where the hypervisor stole at least half the probe's lateness: the machine did not run)."""
    period = np.diff(stamps)
    long = np.flatnonzero(period > 1.5 / FPS)
    if not len(late):
        return len(long), 0, 0
    wake, gap, stolen = late[:, 0], late[:, 1], late[:, 2]
    during = [(wake > stamps[i]) & (wake - gap < stamps[i + 1]) for i in long]
    return (len(long), sum(bool(d.any()) for d in during),
            sum(bool(np.any(d & (stolen >= 0.5 * gap))) for d in during))


# ------------------------------------------------------------------ the observer (this process)
def rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    return float("nan")


def start(args: list[str], env: dict, log: Path) -> subprocess.Popen:
    with open(log, "w") as f:
        return subprocess.Popen(args, env=env, stdout=f, stderr=subprocess.STDOUT, start_new_session=True)


def stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGINT)
    try:
        proc.wait(timeout=15)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=5)


def run_one(bodies: int, a: argparse.Namespace, cloud_file: Path, start_pose, env: dict, logs: Path) -> dict:
    import rclpy  # noqa: PLC0415
    from diagnostic_msgs.msg import DiagnosticArray  # noqa: PLC0415
    from rclpy.node import Node  # noqa: PLC0415

    from demos_ros.msg import BodyFrame  # noqa: PLC0415
    from demos_ros.ros import qos  # noqa: PLC0415

    ns = f"/bench_node_{os.getpid()}_{bodies}"
    ids = [f"demos_{b}" for b in range(bodies)]
    node_args = [sys.executable, "-m", "demos_ros.ros.synthesis_node", "--ros-args", "-r", f"__ns:={ns}",
                 "-p", f"bodies:={ids}", "-p", f"start:=[{start_pose[0]}, {start_pose[1]}, {start_pose[2]}]",
                 "-p", "body_spacing:=0.6", "-p", f"max_cloud_points:={max(a.points, 1000)}"]
    if a.weights:
        node_args += ["-p", f"weights_dir:={a.weights}"]
    for p in a.param:
        node_args += ["-p", p]
    node = start(node_args, env, logs / f"node_{bodies}.log")
    pub = start([sys.executable, str(Path(__file__).resolve()), "--publish", str(cloud_file), "--rate", str(a.rate),
                 "--ns", ns], env, logs / f"publisher_{bodies}.log")
    probe_file = logs / f"probe_{bodies}.npy"
    prb = start([sys.executable, str(Path(__file__).resolve()), "--probe", str(probe_file)], env,
                logs / f"probe_{bodies}.log")
    stamps, diags, rss = [], [], []
    load0 = os.getloadavg()[0]
    try:
        with rclpy.init():
            obs = Node("bench_node_observer", namespace=ns)
            measuring = [False]

            def on_body(m):
                if measuring[0] and m.body_id == ids[0]:
                    stamps.append(m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec)

            def on_diag(arr):
                if measuring[0]:
                    diags.append({kv.key: kv.value for kv in arr.status[0].values})
            obs.create_subscription(BodyFrame, "body", on_body, qos.reliable(depth=200))
            obs.create_subscription(DiagnosticArray, "diagnostics", on_diag, qos.reliable(depth=10))
            first = [False]
            obs.create_subscription(BodyFrame, "body", lambda m: first.__setitem__(0, True), qos.reliable(depth=1))
            deadline = time.monotonic() + 180
            while not first[0] and time.monotonic() < deadline and node.poll() is None:
                rclpy.spin_once(obs, timeout_sec=0.1)
            if not first[0]:
                raise RuntimeError(f"the node sent no body within 180 s; see {logs / f'node_{bodies}.log'}")
            end = time.monotonic() + a.warmup
            while time.monotonic() < end:
                rclpy.spin_once(obs, timeout_sec=0.05)
            measuring[0] = True
            steal0, measure_start = steal_s(), time.time()
            end = time.monotonic() + 60.0 * a.minutes
            next_rss = time.monotonic()
            while time.monotonic() < end and node.poll() is None:
                if time.monotonic() >= next_rss:
                    rss.append(rss_mb(node.pid))
                    next_rss += 1.0
                rclpy.spin_once(obs, timeout_sec=0.01)
            steal = steal_s() - steal0
            obs.destroy_node()
    finally:
        stop(pub)
        stop(node)
        stop(prb)
    late = np.load(probe_file) if probe_file.exists() else np.zeros((0, 3))
    late = late[late[:, 0] >= measure_start] if len(late) else late
    policy_file = Path(str(probe_file) + ".policy")
    probe_fifo = policy_file.exists() and policy_file.read_text() == "True"
    s = np.asarray(stamps)
    long_periods, with_late, stolen = machine_stalls(s, late)
    period = np.diff(s)                                                                 # (n-1,) s
    err = np.abs(period - 1.0 / FPS) * 1e3
    missed = int(np.sum(np.maximum(np.round(period * FPS) - 1, 0)[period > 1.5 / FPS]))
    num = lambda key: np.array([float(d[key]) for d in diags if key in d])  # noqa: E731
    r = np.asarray(rss)
    tenth = max(1, len(r) // 10)
    last = diags[-1] if diags else {}
    return {"bodies": bodies, "seconds": 60.0 * a.minutes, "points": a.points, "cloud_rate_hz": a.rate,
            "messages": int(len(s)), "rate_hz": float((len(s) - 1) / (s[-1] - s[0])) if len(s) > 1 else 0.0,
            "period_error_ms": {"p50": float(np.percentile(err, 50)), "p99": float(np.percentile(err, 99)),
                                "max": float(err.max())} if len(err) else {},
            "missed_ticks": missed,
            "tick_ms": {"p50": float(np.median(num("tick_ms_p50"))), "p99": float(np.median(num("tick_ms_p99"))),
                        "p99_max": float(num("tick_ms_p99").max())} if diags else {},
            "cloud_to_tick_ms": {"p50": float(np.median(num("cloud_to_tick_ms_p50"))),
                                 "p99": float(np.median(num("cloud_to_tick_ms_p99")))} if diags else {},
            "cloud_prepare_ms_median": float(np.median(num("cloud_prepare_ms"))) if diags else None,
            "clouds": {k: int(last.get(f"clouds_{k}", 0)) for k in ("received", "superseded", "prepared", "rejected")},
            "step_failures": int(last.get("step_failures", 0)),
            "tick_ms_max": float(num("tick_ms_max")[10:].max()) if len(num("tick_ms_max")) > 10 else None,
            "gc": {"collections": int(last.get("gc_collections", 0)),
                   "pause_ms_max": float(last.get("gc_pause_ms_max", "nan"))},
            "largest_periods_ms": sorted((float(v) for v in period * 1e3), reverse=True)[:5],
            "stalls": {"long_periods": long_periods, "with_probe_late": with_late, "with_steal": stolen,
                       "probe_late": int(len(late)), "probe_late_ms_max": float(late[:, 1].max() * 1e3) if len(late) else 0.0,
                       "probe_late_ms_total": float(late[:, 1].sum() * 1e3),
                       "stolen_during_probe_late_ms": float(late[:, 2].sum() * 1e3), "steal_s": float(steal),
                       "probe_fifo": probe_fifo,
                       "probe_late_at": [[float(w - measure_start), float(g * 1e3), float(st * 1e3)]
                                         for w, g, st in late]},
            "rss_mb": {"start": float(r[:tenth].mean()), "end": float(r[-tenth:].mean()),
                       "growth_pct": float(100 * (r[-tenth:].mean() / r[:tenth].mean() - 1))} if len(r) else {},
            "load_average": [load0, os.getloadavg()[0]]}


def table(runs: list[dict]) -> str:
    head = ("| bodies | rate (Hz) | period error p50 / p99 / max (ms) | missed | tick p50 / p99 / p99 max (ms) "
            "| cloud → tick p50 / p99 (ms) | prepare (ms) | clouds recv / superseded / prepared | RSS start → end (MB) "
            "| load |")
    rows = [head, "|" + "---|" * 10]
    for r in runs:
        pe, tk, ct, rs = r["period_error_ms"], r["tick_ms"], r["cloud_to_tick_ms"], r["rss_mb"]
        c = r["clouds"]
        rows.append(f"| {r['bodies']} | {r['rate_hz']:.2f} | {pe['p50']:.1f} / {pe['p99']:.1f} / {pe['max']:.0f} "
                    f"| {r['missed_ticks']} | {tk['p50']:.1f} / {tk['p99']:.1f} / {tk['p99_max']:.0f} "
                    f"| {ct['p50']:.0f} / {ct['p99']:.0f} | {r['cloud_prepare_ms_median']:.0f} "
                    f"| {c['received']} / {c['superseded']} / {c['prepared']} "
                    f"| {rs['start']:.0f} → {rs['end']:.0f} ({rs['growth_pct']:+.1f} %) "
                    f"| {r['load_average'][0]:.1f}–{r['load_average'][1]:.1f} |")
    for r in runs:                                       # a stall (long period, short ticks) or a long tick?
        rows.append(f"{r['bodies']} bodies: longest tick {r['tick_ms_max'] or 0:.0f} ms, {r['gc']['collections']} "
                    f"garbage-collector passes (longest {r['gc']['pause_ms_max']:.1f} ms), longest periods "
                    + ", ".join(f"{p:.0f}" for p in r["largest_periods_ms"]) + " ms; "
                    f"{r['stalls']['long_periods']} periods over 1.5 nominal, {r['stalls']['with_probe_late']} of them "
                    f"while the idle probe was late too, {r['stalls']['with_steal']} while the hypervisor stole the "
                    f"CPU ({r['stalls']['probe_late']} late wake-ups, longest "
                    f"{r['stalls']['probe_late_ms_max']:.0f} ms, {r['stalls']['probe_late_ms_total']:.0f} ms in all, "
                    f"{r['stalls']['stolen_during_probe_late_ms']:.0f} CPU ms stolen by the hypervisor meanwhile); "
                    f"hypervisor steal over the run {r['stalls']['steal_s']:.2f} CPU s")
        st = r["stalls"]
        rows.append(f"{r['bodies']} bodies: the probe (" + ("SCHED_FIFO " + str(PROBE_PRIORITY) if st["probe_fifo"]
                    else "normal policy") + ") late at " + (", ".join(
                        f"{t:.1f} s ({g:.0f} ms, {sl:.0f} stolen)" for t, g, sl in st["probe_late_at"][:12]) or "no time")
                    + (" …" if len(st["probe_late_at"]) > 12 else ""))
    return "\n".join(rows)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=1.0, help="measured minutes per body count")
    ap.add_argument("--bodies", type=int, nargs="+", default=[1, 4, 8])
    ap.add_argument("--points", type=int, default=300_000)
    ap.add_argument("--rate", type=float, default=10.0, help="clouds per second")
    ap.add_argument("--warmup", type=float, default=5.0, help="s after the first body before measuring")
    ap.add_argument("--weights", default="", help="networks directory (default: the shipped weights)")
    ap.add_argument("--param", action="append", default=[], metavar="NAME:=VALUE",
                    help="another synthesis_node parameter, e.g. ingest_nice:=19 (repeatable)")
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--publish", default=None, help=argparse.SUPPRESS)     # child: the cloud publisher
    ap.add_argument("--ns", default="", help=argparse.SUPPRESS)
    ap.add_argument("--probe", default=None, help=argparse.SUPPRESS)       # child: the stall probe
    a = ap.parse_args()
    if a.probe:
        probe(a.probe)
        return 0
    if a.publish:
        publish(a.publish, a.rate, a.ns)
        return 0
    env = dict(os.environ)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.setdefault("ROS_DOMAIN_ID", str(random.randint(1, 100)))
    env["FASTDDS_DEFAULT_PROFILES_FILE"] = str(PROFILE)
    env.setdefault("AMENT_PREFIX_PATH", sys.prefix)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(REPO), env.get("PYTHONPATH", "")) if p)
    os.environ.update({k: env[k] for k in ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_DOMAIN_ID",
                                            "FASTDDS_DEFAULT_PROFILES_FILE")})
    cloud, start_pose = scene_cloud(a.points)
    runs = []
    with tempfile.TemporaryDirectory(prefix="bench_node_") as tmp:
        tmp = Path(tmp)
        np.save(tmp / "cloud.npy", cloud)
        for bodies in a.bodies:
            print(f"{bodies} bodies: {a.minutes:g} min with {a.points} points at {a.rate:g} Hz ...", flush=True)
            runs.append(run_one(bodies, a, tmp / "cloud.npy", start_pose, env, tmp))
            print(table(runs[-1:]), flush=True)
    print("\n" + table(runs))
    emit_json({"benchmark": "node", "node_parameters": a.param, "runs": runs}, a.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
