"""Benchmark of same-machine PointCloud2 delivery: the default Fast DDS transport vs the shipped profile.

    .venv/bin/python bench/transport.py [--json PATH] [--points 30000 100000 300000] [--rate 10]
                                        [--clouds 30] [--one-sided] [--profile FILE]

For every cloud size and transport set-up a subscriber and a publisher run as
two processes of their own (as ``scenario_node`` and ``perception_node`` do).
The publisher sends ``--clouds`` PointCloud2 messages (x, y, z, rgb float32:
``point_step`` 16, so 30 k / 100 k / 300 k points are 0.48 / 1.6 / 4.8 MB) at
``--rate`` Hz with the QoS ``scenario_node`` uses for its clouds (reliable,
depth 2); the subscriber reads them as ``perception_node`` does (sensor-data
QoS: best effort, keep last 5).  It reports received / sent per size for

* ``default``: no profile file on either side (Fast DDS's stock UDP + small
  shared-memory segment);
* ``profile``: ``config/ros/fastdds_shm.xml`` (or ``--profile``) on both sides,
  loaded through ``FASTDDS_DEFAULT_PROFILES_FILE``;
* with ``--one-sided``, also the profile on the publisher only and on the
  subscriber only (what each side needs).

Every process runs with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST on one domain
per run (ROS_DOMAIN_ID when set, else a random one) and a topic of its own
per pair.  The publisher starts sending only once the subscriber has matched
it, so discovery does not count as loss.  A run takes about 5 s per pair
(process start-up, 3 s of clouds at the defaults).
"""
from __future__ import annotations

import argparse
import json
import os
import random
import subprocess
import sys
import threading
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from _report import emit_json  # noqa: E402  (bench/_report.py)

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))  # run from a source checkout

SHIPPED_PROFILE = REPO / "config" / "ros" / "fastdds_shm.xml"
PROFILE_VARS = ("FASTDDS_DEFAULT_PROFILES_FILE", "FASTRTPS_DEFAULT_PROFILES_FILE")
POINT_STEP = 16  # x, y, z, rgb float32
STEP_TIMEOUT_S = 30.0  # for each hand-shake with a child (start-up, matching, results)


@dataclass(frozen=True)
class Setup:
    """Which side of a publisher/subscriber pair loads the profile file."""
    name: str
    publisher_profile: bool
    subscriber_profile: bool


SETUPS = (Setup("default", False, False), Setup("profile", True, True))
ONE_SIDED = (Setup("profile on publisher only", True, False), Setup("profile on subscriber only", False, True))


@dataclass
class Result:
    setup: str
    publisher_profile: bool
    subscriber_profile: bool
    points: int
    megabytes: float
    sent: int
    received: int

    @property
    def delivered(self) -> float:
        return self.received / self.sent if self.sent else 0.0


# --- the two child processes ---------------------------------------------------------------------

def _stdin_closed() -> threading.Event:
    """An event set when the parent closes this process's stdin (its 'stop')."""
    done = threading.Event()

    def wait() -> None:
        for _ in sys.stdin:
            pass
        done.set()

    threading.Thread(target=wait, daemon=True).start()
    return done


def run_subscriber(topic: str) -> int:
    """Count clouds on ``topic``; print 'ready' once a publisher is matched, the count at stdin EOF."""
    import rclpy
    from rclpy.node import Node
    from sensor_msgs.msg import PointCloud2

    from demos_ros.ros import qos

    received = []
    with rclpy.init():
        node = Node("transport_bench_subscriber")
        node.create_subscription(PointCloud2, topic, lambda msg: received.append(len(msg.data)),
                                 qos.sensor_data())
        stop = _stdin_closed()
        ready = False
        while not stop.is_set():
            rclpy.spin_once(node, timeout_sec=0.05)
            if not ready and node.count_publishers(topic) > 0:
                ready = True
                print("ready", flush=True)
        node.destroy_node()
    print(json.dumps({"received": len(received), "bytes": sorted(set(received))}), flush=True)
    return 0


def run_publisher(topic: str, points: int, clouds: int, rate: float) -> int:
    """Publish ``clouds`` clouds of ``points`` points at ``rate`` Hz after a 'go' line on stdin."""
    import numpy as np
    import rclpy
    from rclpy.node import Node
    from sensor_msgs.msg import PointCloud2

    from demos_ros.ros import qos
    from demos_ros.ros.pointcloud2 import create_cloud

    rng = np.random.default_rng(0)
    with rclpy.init():
        node = Node("transport_bench_publisher")
        pub = node.create_publisher(PointCloud2, topic, qos.reliable(depth=2))
        msg = create_cloud("map", rng.uniform(-5, 5, (points, 3)).astype(np.float32),
                           rng.integers(0, 256, (points, 3), dtype=np.uint8))
        assert len(msg.data) == points * POINT_STEP, len(msg.data)
        print("ready", flush=True)
        if sys.stdin.readline().strip() != "go":
            return 1
        start = time.monotonic()
        for k in range(clouds):
            time.sleep(max(0.0, start + k / rate - time.monotonic()))
            msg.header.stamp = node.get_clock().now().to_msg()
            pub.publish(msg)
        print(json.dumps({"sent": clouds}), flush=True)
        _stdin_closed().wait()  # stay alive (and keep the segment) until the subscriber has counted
        node.destroy_node()
    return 0


# --- the parent ----------------------------------------------------------------------------------

def child_env(domain_id: int, profile: Path | None) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in PROFILE_VARS}
    env.update(ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(domain_id))
    if profile is not None:
        env["FASTDDS_DEFAULT_PROFILES_FILE"] = str(profile)
    return env


def read_line(proc: subprocess.Popen, what: str) -> str:
    """The next stdout line of ``proc``, or a RuntimeError after STEP_TIMEOUT_S or at its exit."""
    box: list[str] = []
    reader = threading.Thread(target=lambda: box.append(proc.stdout.readline()), daemon=True)
    reader.start()
    reader.join(STEP_TIMEOUT_S)
    if not box or not box[0]:
        raise RuntimeError(f"no '{what}' from {proc.args[2:]} (exit code {proc.poll()}); see its stderr above")
    return box[0].strip()


def measure(setup: Setup, points: int, args, domain_id: int, topic: str) -> Result:
    """One subscriber and one publisher process; the clouds the subscriber got of those sent."""
    me = [sys.executable, str(Path(__file__).resolve())]
    popen = dict(stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    sub = subprocess.Popen(me + ["--role", "sub", "--topic", topic],
                           env=child_env(domain_id, args.profile if setup.subscriber_profile else None), **popen)
    pub = subprocess.Popen(me + ["--role", "pub", "--topic", topic, "--points", str(points),
                                 "--clouds", str(args.clouds), "--rate", str(args.rate)],
                           env=child_env(domain_id, args.profile if setup.publisher_profile else None), **popen)
    try:
        read_line(pub, "ready")
        read_line(sub, "ready")          # the subscriber has matched the publisher
        time.sleep(0.5)                  # and the publisher the subscriber (discovery runs both ways)
        pub.stdin.write("go\n")
        pub.stdin.flush()
        sent = json.loads(read_line(pub, "sent"))["sent"]
        time.sleep(1.0)                  # let the last clouds arrive
        sub.stdin.close()
        received = json.loads(read_line(sub, "received"))["received"]
    finally:
        for proc in (sub, pub):
            if not proc.stdin.closed:
                proc.stdin.close()
        for proc in (sub, pub):
            try:
                proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
    return Result(setup.name, setup.publisher_profile, setup.subscriber_profile, points,
                  round(points * POINT_STEP / 1e6, 2), sent, received)


def print_table(results: list[Result], args) -> None:
    sizes = sorted({r.points for r in results})
    setups = list(dict.fromkeys(r.setup for r in results))
    by_key = {(r.setup, r.points): r for r in results}
    print(f"\nPointCloud2 delivered, received/sent ({args.clouds} clouds at {args.rate:g} Hz, "
          f"reliable publisher depth 2 -> best-effort subscriber depth 5, same machine)")
    head = f"{'transport':<30}" + "".join(f"{f'{n * POINT_STEP / 1e6:.2f} MB':>16}" for n in sizes)
    print(head + "\n" + "-" * len(head))
    for name in setups:
        cells = []
        for n in sizes:
            r = by_key.get((name, n))
            cells.append(f"{f'{r.received}/{r.sent} ({r.delivered:.0%})' if r else '-':>16}")
        print(f"{name:<30}" + "".join(cells))
    print(f"profile: {args.profile}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", type=Path, help="also write the JSON result here")
    ap.add_argument("--points", type=int, nargs="+", default=[30_000, 100_000, 300_000],
                    help="cloud sizes in points (16 bytes each)")
    ap.add_argument("--rate", type=float, default=10.0, help="publishing rate (Hz)")
    ap.add_argument("--clouds", type=int, default=30, help="clouds per size and set-up")
    ap.add_argument("--profile", type=Path, default=SHIPPED_PROFILE, help="Fast DDS XML profile to compare")
    ap.add_argument("--one-sided", action="store_true",
                    help="also measure the profile on the publisher only and on the subscriber only")
    ap.add_argument("--role", choices=("pub", "sub"), help=argparse.SUPPRESS)
    ap.add_argument("--topic", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.role == "sub":
        return run_subscriber(args.topic)
    if args.role == "pub":
        return run_publisher(args.topic, args.points[0], args.clouds, args.rate)

    if not args.profile.is_file():
        ap.error(f"no profile file {args.profile}")
    args.profile = args.profile.resolve()
    domain_id = int(os.environ.get("ROS_DOMAIN_ID") or random.randint(1, 100))
    setups = SETUPS + (ONE_SIDED if args.one_sided else ())
    results = []
    t0 = time.monotonic()
    for k, (setup, points) in enumerate((s, n) for s in setups for n in args.points):
        print(f"{setup.name}: {points:,} points ...", file=sys.stderr, flush=True)
        results.append(measure(setup, points, args, domain_id, f"transport_bench_{os.getpid()}_{k}"))
    print_table(results, args)
    out = {
        "rate_hz": args.rate, "clouds": args.clouds, "point_step": POINT_STEP, "profile": str(args.profile),
        "ros_domain_id": domain_id, "wall_s": round(time.monotonic() - t0, 1),
        "results": [dict(asdict(r), delivered=round(r.delivered, 3)) for r in results],
    }
    emit_json(out, args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
