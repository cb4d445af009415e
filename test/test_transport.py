"""Large clouds arrive between processes on one machine with the shipped Fast DDS profile.

Runs bench/transport.py (a publisher and a subscriber process per cloud size,
the QoS of scenario_node -> perception_node) at a low rate so that a loaded
machine does not decide the result. With Fast DDS's stock transports most
clouds of 1.6 MB and 4.8 MB are lost (the benchmark reports that row too); with
the profile on the publisher they arrive.
"""
import json
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def test_large_clouds_arrive_with_the_shipped_profile(tmp_path):
    out = tmp_path / "transport.json"
    run = subprocess.run([sys.executable, str(REPO / "bench" / "transport.py"), "--points", "100000", "300000",
                          "--clouds", "10", "--rate", "5", "--json", str(out)],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    result = json.loads(out.read_text())
    assert result["profile"] == str(REPO / "config" / "ros" / "fastdds_shm.xml")
    rows = {(r["setup"], r["points"]): r for r in result["results"]}
    table = run.stdout[run.stdout.index("PointCloud2 delivered"):run.stdout.index("JSON:")]
    for points in (100_000, 300_000):
        r = rows[("profile", points)]
        assert r["sent"] == 10 and r["received"] >= 8, table
