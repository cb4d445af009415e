"""Benchmark of one synthesis tick of the networks (paper §3.3, §4.2: 4.9 ms on an RTX 3090).

    .venv/bin/python bench/networks.py [--json PATH] [--batches 1 8] [--rounds 3] [--no-compile] [--quick]

On one torch thread, with the shipped GoalNet, RouteNet and PoseNet
(``demos_ros/weights``; without them, untrained networks of the
``config/nets.yaml`` defaults, ``torch.manual_seed(0)``: the cost of a
forward does not depend on the weights' values), for batch 1 and batch 8:

* **tick** = ``hypothesise``: RouteNet's condition features (scene feature
  f_s = f_p ⊕ f_a ⊕ f_b and the start-goal LSTM f_g, computed once and shared
  with PoseNet), RouteNet's head, PoseNet's sample (f_r, LSTM route query ->
  ŝ, ω̂ -> p̂, mixture of experts -> P̂); **GoalNet** (``sample``: its own
  scene encoder, condition, decoder) as a separate row, as the synthesis
  calls it only when a new goal is sampled; and the tick with a sampled goal;
* the same tick through the faster paths tried, in the same run and
  interleaved with eager so that load changes hit all alike: TorchScript
  (``torch.jit.trace`` + ``torch.jit.freeze``), ``torch.compile`` (inductor,
  when it works on this CPU build), onnxruntime only when it is installed;
  their outputs are checked against eager's and their p50 ratios to eager
  reported;
* a baseline in the same run: the tick as the networks were first merged --
  the first formulation of the point MLP (all bodies at once, bias and ReLU
  before the masked max) and of the mixture of experts (every expert's
  first-layer output, then blended), and point MLP widths [64, 128] -- to
  show what the present formulation and sizes gain (the formulations alone
  are also checked to give eager's outputs on the same weights);
* the parts of the eager tick (encode, route head, PoseNet sample);
* p50 / p99 over ``rounds x repeats`` ticks (and the p50 of each round);
* peak memory of eager ticks, in a fresh process per batch size: the peak
  resident set size (``resource`` ``ru_maxrss``, i.e. VmHWM) minus the
  resident size before the ticks, for the first tick (one-time library
  set-up included) and for 20 steady ticks (peak reset through
  ``/proc/self/clear_refs`` after 3 warm-up ticks); tracemalloc does not see
  torch's allocations, so it is not used;
* a ``torch.profiler`` summary of eager ticks: top operators by self CPU time.

The inputs are random tensors with the shapes the perception gives
(SAP ``L1 x L2``, BEP ``M x M``, K1 nearest points, all of them real).
Numbers come from a shared 2-core machine and are noisy (+-30 % between
runs); the load average is recorded with them.
"""
from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse
import copy
import dataclasses
import importlib.util
import json
import resource
import subprocess
import sys
import time
import types
from pathlib import Path
from typing import Callable

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run from a source checkout

from _report import emit_json  # noqa: E402  (bench/_report.py)
from demos_ros.core import rotations  # noqa: E402
from demos_ros.core.constants import FPS, NUM_BETAS, START_POSE_DIM  # noqa: E402
from demos_ros.core.nets.bundle import load_networks  # noqa: E402
from demos_ros.core.nets.checkpoint import CheckpointError  # noqa: E402
from demos_ros.core.nets.config import NetsConfig  # noqa: E402
from demos_ros.core.nets.encoders import PointEncoder  # noqa: E402
from demos_ros.core.nets.goalnet import GoalNet  # noqa: E402
from demos_ros.core.nets.hypothesis import hypothesise  # noqa: E402
from demos_ros.core.nets.inputs import NetInputs  # noqa: E402
from demos_ros.core.nets.posenet import MixtureOfExperts, PoseNet  # noqa: E402
from demos_ros.core.nets.routenet import RouteNet  # noqa: E402
from demos_ros.core.synthesis.config import SynthesisConfig  # noqa: E402
from demos_ros.core.synthesis.traced_networks import TickModule  # noqa: E402

torch.set_num_threads(1)
torch.set_flush_denormal(True)   # as the synthesis entry points do: subnormal floats cost ~5 % of a tick

INPUT_NAMES = ("r0", "betas", "start_pose", "phase0", "goal_t", "goal_r", "sap", "sap_mask", "bep", "bep_mask",
               "points", "points_mask")
OUTPUT_NAMES = ("route_t", "route_r", "pose", "state_prob", "phase")
FIRST_POINT_WIDTHS = (64, 128)          # config/nets.yaml point_widths as first merged
BASELINE = "eager, as first merged"


# -- inputs and networks ----------------------------------------------------------------
def tick_inputs(cfg: NetsConfig, B: int, seed: int = 0) -> NetInputs:
    """Random body-frame inputs of B bodies with the perception's shapes (every point real)."""
    g = torch.Generator().manual_seed(seed)
    s = cfg.scene
    L1, L2 = s.sap_shape
    tilt = rotations.axis_angle_to_matrix(0.1 * torch.randn(B, 3, generator=g))    # (B, 3, 3) heading 0
    return NetInputs(
        r0=rotations.matrix_to_rot6d(tilt), betas=torch.randn(B, NUM_BETAS, generator=g),
        start_pose=torch.randn(B, START_POSE_DIM, generator=g), phase0=torch.rand(B, generator=g),
        goal_t=torch.randn(B, 3, generator=g) * torch.tensor([3.0, 3.0, 0.1]),
        goal_r=rotations.matrix_to_rot6d(rotations.matrix_from_yaw(torch.randn(B, generator=g))),
        sap=5 * torch.rand(B, L1, L2, generator=g), sap_mask=torch.rand(B, L1, L2, generator=g) > 0.2,
        bep=torch.rand(B, s.bep_size, s.bep_size, generator=g) - 0.5,
        bep_mask=torch.rand(B, s.bep_size, s.bep_size, generator=g) > 0.2,
        points=2 * torch.randn(B, s.num_points, 3, generator=g),
        points_mask=torch.ones(B, s.num_points, dtype=torch.bool))


def build_networks(cfg: NetsConfig) -> tuple[RouteNet, PoseNet, GoalNet]:
    """The shipped networks (demos_ros/weights) when they load and match ``cfg``, else untrained ones
    of ``cfg`` (a forward costs the same whatever the weights' values)."""
    try:
        nets = load_networks()
        if nets.route.config == cfg:
            return nets.route, nets.pose, nets.goal
    except CheckpointError:
        pass
    torch.manual_seed(0)                                    # untrained weights: timing only
    route = RouteNet.build(cfg).eval()
    pose = PoseNet.build(cfg, *route.condition_dim).eval()
    goal = GoalNet.build(cfg).eval()
    return route, pose, goal


def tensors_of(x: NetInputs) -> tuple[torch.Tensor, ...]:
    return tuple(getattr(x, n) for n in INPUT_NAMES)


# -- the first formulation (baseline) ---------------------------------------------------
def _points_batched(self: PointEncoder, points: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """f_p as first written: the point MLP on every body at once, masked by zeroing, then the max."""
    h = self.point_mlp(points)                                             # (B, N, W), >= 0
    h = (h * mask[..., None].to(h.dtype)).amax(1)                          # (B, W)
    return F.relu(self.fc(h))


def _moe_every_expert(self: MixtureOfExperts, x_const, x_frame, alpha):
    """The mixture as first written: every expert's first-layer output (BK, E, H0), then blended."""
    B, K, _ = x_frame.shape
    E = self.num_experts
    a = alpha.reshape(B * K, 1, E)
    u = self._experts(x_const, self.w0_const) + self.b0                    # (B, E, H0)
    v = self._experts(x_frame.reshape(B * K, -1), self.w0_frame)           # (BK, E, H0)
    y = (v.reshape(B, K, E, -1) + u[:, None]).reshape(B * K, E, -1)        # (BK, E, H0)
    h = torch.bmm(a, y)[:, 0]
    for w, b in zip(self.weights, self.biases):
        y = self._experts(F.elu(h), w) + b
        h = torch.bmm(a, y)[:, 0]
    return h.reshape(B, K, -1)


def first_formulation(route: RouteNet, pose: PoseNet) -> tuple[RouteNet, PoseNet]:
    """Copies of the networks (same weights) whose point MLP and experts run the first formulation."""
    route, pose = copy.deepcopy(route), copy.deepcopy(pose)
    if route.scene.points is not None:
        route.scene.points.forward = types.MethodType(_points_batched, route.scene.points)
    pose.experts.forward = types.MethodType(_moe_every_expert, pose.experts)
    return route, pose


# -- timing ---------------------------------------------------------------------------
def _stats(samples_s: list[float], rounds: list[list[float]]) -> dict:
    a = np.asarray(samples_s) * 1e3
    return {"p50_ms": float(np.median(a)), "p99_ms": float(np.percentile(a, 99)), "min_ms": float(a.min()),
            "round_p50_ms": [float(np.median(np.asarray(r) * 1e3)) for r in rounds], "n": int(a.size)}


def _no_grad_call(fn, args):
    """A zero-argument callable running ``fn(*args)`` under ``torch.no_grad``."""
    def call():
        with torch.no_grad():
            return fn(*args)
    return call


def time_interleaved(fns: dict[str, Callable[[], object]], rounds: int, repeats: int, warmup: int = 5) -> dict:
    """Each repetition calls every function once, in turn; stats per function."""
    for _ in range(warmup):
        for fn in fns.values():
            fn()
    per = {k: [[] for _ in range(rounds)] for k in fns}
    for r in range(rounds):
        for _ in range(repeats):
            for k, fn in fns.items():
                t0 = time.perf_counter()
                fn()
                per[k][r].append(time.perf_counter() - t0)
    return {k: _stats([t for rr in v for t in rr], v) for k, v in per.items()}


def max_abs_diff(a, b) -> float:
    return float(max((x - y).abs().max() for x, y in zip(a, b)))


# -- faster paths ---------------------------------------------------------------------
def try_trace(tick: TickModule, args: tuple) -> tuple[object, dict]:
    t0 = time.perf_counter()
    try:
        with torch.inference_mode(False), torch.no_grad():
            traced = torch.jit.freeze(torch.jit.trace(tick, args, check_trace=False))
            for _ in range(3):                             # the profiling executor optimises on early calls
                traced(*args)
    except Exception as exc:                                # report, do not fail the benchmark
        return None, {"error": f"{type(exc).__name__}: {str(exc).splitlines()[0][:300]}"}
    return traced, {"build_s": time.perf_counter() - t0}


def try_compile(tick: TickModule, args: tuple) -> tuple[object, dict]:
    t0 = time.perf_counter()
    try:
        compiled = torch.compile(tick, dynamic=False)
        with torch.no_grad():
            compiled(*args)
    except Exception as exc:
        return None, {"error": f"{type(exc).__name__}: {str(exc).splitlines()[0][:300]}"}
    return compiled, {"build_s": time.perf_counter() - t0}


def try_onnxruntime() -> dict:
    if importlib.util.find_spec("onnxruntime") is None:
        return {"error": "onnxruntime is not installed in this environment (not tried)"}
    return {"error": "onnxruntime is installed but this benchmark does not export to ONNX yet"}


# -- profile and memory ---------------------------------------------------------------
def profile_tick(fn: Callable[[], object], ticks: int = 20, top: int = 12) -> dict:
    fn()
    with torch.profiler.profile(activities=[torch.profiler.ProfilerActivity.CPU]) as prof:
        for _ in range(ticks):
            fn()
    rows = sorted(prof.key_averages(), key=lambda e: e.self_cpu_time_total, reverse=True)
    total = sum(e.self_cpu_time_total for e in rows) or 1.0
    return {"ticks": ticks, "self_cpu_ms_per_tick_total": total / ticks / 1e3,
            "top_ops": [{"op": e.key, "self_ms_per_tick": e.self_cpu_time_total / ticks / 1e3,
                         "share": e.self_cpu_time_total / total, "calls_per_tick": e.count / ticks}
                        for e in rows[:top]]}


def _status_kib(key: str) -> int:
    """A ``/proc/self/status`` entry in KiB (VmRSS: resident now, VmHWM: its peak)."""
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith(key + ":"):
                return int(line.split()[1])
    raise KeyError(key)


def _reset_peak_rss() -> bool:
    """Reset VmHWM (the peak that ``ru_maxrss`` reports) to the present RSS; False where not allowed."""
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
        return True
    except OSError:
        return False


def _shipped_loads() -> bool:
    try:
        load_networks()
        return True
    except CheckpointError:
        return False


def memory_child(B: int) -> dict:
    """In a fresh process: peak RSS of the first eager tick and of 20 steady ticks over the RSS before them."""
    cfg = NetsConfig.from_config()
    route, pose, _ = build_networks(cfg)
    x = tick_inputs(cfg, B)
    gen = torch.Generator().manual_seed(0)
    out = {"batch": B}
    with torch.inference_mode():
        reset = _reset_peak_rss()                       # else the peak may still be the build's
        rss0 = _status_kib("VmRSS")
        hypothesise(route, pose, x, gen)
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss                # KiB on Linux (= VmHWM)
        out["first_tick_peak_delta_mib"] = (peak - rss0) / 1024                  # incl. one-time library set-up
        out["peak_reset"] = reset
        for _ in range(3):
            hypothesise(route, pose, x, gen)
        if _reset_peak_rss():
            rss1 = _status_kib("VmRSS")
            for _ in range(20):
                hypothesise(route, pose, x, gen)
            out["steady_tick_peak_delta_mib"] = (_status_kib("VmHWM") - rss1) / 1024
        out["rss_mib"] = _status_kib("VmRSS") / 1024
    return out


def measure_memory(B: int) -> dict:
    cmd = [sys.executable, str(Path(__file__).resolve()), "--memory-child", str(B)]
    try:
        out = subprocess.run(cmd, capture_output=True, text=True, timeout=300, check=True).stdout
        return json.loads(out.strip().splitlines()[-1])
    except (subprocess.SubprocessError, ValueError, IndexError) as exc:
        return {"batch": B, "error": f"{type(exc).__name__}: {exc}"}


# -- one batch size ---------------------------------------------------------------------
def bench_batch(cfg, nets, B: int, rounds: int, repeats: int, use_compile: bool) -> dict:
    route, pose, goal = nets
    x = tick_inputs(cfg, B)
    gen = torch.Generator().manual_seed(0)
    z = torch.randn(B, pose.latent_dim, generator=torch.Generator().manual_seed(1))
    max_speed = SynthesisConfig.from_config().loop.max_speed          # the route limit as the loop applies it
    max_len = torch.full((B,), float("inf") if max_speed is None else max_speed * route.horizon / FPS)
    args = (*tensors_of(x), z, max_len)
    tick = TickModule(route, pose).eval()
    res: dict = {"batch": B}
    with torch.inference_mode():
        ref = tick(*args)
        res["first_formulation_max_abs_diff"] = max_abs_diff(TickModule(*first_formulation(route, pose))(*args), ref)
    # the baseline: the networks as first merged (first formulation, point MLP widths [64, 128])
    route0, pose0, _ = build_networks(dataclasses.replace(cfg, scene=dataclasses.replace(
        cfg.scene, point_widths=FIRST_POINT_WIDTHS)))
    route0, pose0 = first_formulation(route0, pose0)
    paths: dict[str, Callable[[], object]] = {}
    traced, res["torchscript_trace"] = try_trace(tick, args)
    compiled = None
    if use_compile:
        compiled, res["torch_compile"] = try_compile(tick, args)
    else:
        res["torch_compile"] = {"error": "skipped (--no-compile)"}
    res["onnxruntime"] = try_onnxruntime()

    def eager():
        with torch.inference_mode():
            return hypothesise(route, pose, x, gen)

    def eager_first():
        with torch.inference_mode():
            return hypothesise(route0, pose0, x, gen)

    def goalnet():
        with torch.inference_mode():
            return goal.sample(x, gen)

    def goal_and_tick():
        with torch.inference_mode():
            g = goal.sample(x, gen)
            xg = NetInputs(**{**{n: getattr(x, n) for n in INPUT_NAMES}, "goal_t": g.t, "goal_r": g.r})
            return hypothesise(route, pose, xg, gen)

    paths = {"eager": eager, BASELINE: eager_first}
    for key, label, fast in (("torchscript_trace", "torchscript trace + freeze", traced),
                             ("torch_compile", "torch.compile", compiled)):
        if fast is None:
            continue
        with torch.no_grad():
            res[key]["max_abs_diff"] = max_abs_diff(fast(*args), ref)
        paths[label] = _no_grad_call(fast, args)
    paths["GoalNet.sample"] = goalnet
    paths["GoalNet + tick"] = goal_and_tick
    res["paths"] = time_interleaved(paths, rounds, repeats)
    base = res["paths"]["eager"]["p50_ms"]
    for k, v in res["paths"].items():
        v["ratio_to_eager"] = v["p50_ms"] / base

    with torch.inference_mode():
        c = route.encode(x)
        t, r = route.decode(c)
        parts = {"RouteNet.encode (f_s, f_g)": lambda: route.encode(x),
                 "scene feature f_s": lambda: route.scene(x),
                 "RouteNet.decode (head)": lambda: route.decode(c),
                 "PoseNet.sample": lambda: pose.sample(x, c, t, r, gen)}
        res["eager_parts"] = {k: v["p50_ms"] for k, v in time_interleaved(parts, 1, max(repeats // 2, 10)).items()}
    res["profile_eager"] = profile_tick(eager)
    return res


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", type=Path, help="also write the JSON result here")
    ap.add_argument("--batches", type=int, nargs="+", default=[1, 8])
    ap.add_argument("--rounds", type=int, default=3, help="rounds of interleaved repeats")
    ap.add_argument("--repeats", type=int, default=0, help="ticks per round and path (0: 200 at batch 1, "
                    "100 above)")
    ap.add_argument("--no-compile", action="store_true", help="skip torch.compile (its build takes minutes)")
    ap.add_argument("--quick", action="store_true", help="few repeats (smoke run)")
    ap.add_argument("--memory-child", type=int, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.memory_child is not None:
        print(json.dumps(memory_child(args.memory_child)))
        return

    cfg = NetsConfig.from_config()
    nets = build_networks(cfg)
    route, pose, goal = nets
    count = lambda m: sum(p.numel() for p in m.parameters())  # noqa: E731
    out: dict = {"torch": torch.__version__, "torch_threads": torch.get_num_threads(),
                 "weights": ("shipped (demos_ros/weights)" if getattr(route, "config", None) == cfg and
                             _shipped_loads() else "untrained (torch.manual_seed(0)), config/nets.yaml defaults"),
                 "parameters": {"RouteNet": count(route), "PoseNet": count(pose), "GoalNet": count(goal)},
                 "scene_inputs": {"sap": list(cfg.scene.sap_shape), "bep": cfg.scene.bep_size,
                                  "points": cfg.scene.num_points},
                 "load_average_start": list(os.getloadavg()),
                 "machine_note": "shared 2-core machine; expect +-30 % between runs",
                 "memory_method": "peak resident set size (ru_maxrss / VmHWM) minus the RSS before the ticks, in a "
                                  "fresh process per batch: first tick (with one-time library set-up), and 20 "
                                  "ticks after 3 warm-up ticks with the peak reset (/proc/self/clear_refs); "
                                  "tracemalloc does not see torch's allocator",
                 "targets_ms": {"1": 4.9, "8": 15.0}, "batches": {}}
    rounds = 1 if args.quick else args.rounds
    for B in args.batches:
        repeats = 20 if args.quick else (args.repeats or (200 if B == 1 else 100))
        out["batches"][str(B)] = bench_batch(cfg, nets, B, rounds, repeats, not args.no_compile)
        out["batches"][str(B)]["memory"] = measure_memory(B)
    out["load_average_end"] = list(os.getloadavg())

    p = out["parameters"]
    print(f"networks: RouteNet {p['RouteNet'] / 1e6:.2f} M, PoseNet {p['PoseNet'] / 1e6:.2f} M, GoalNet "
          f"{p['GoalNet'] / 1e6:.2f} M parameters ({out['weights']}); torch {out['torch']}, 1 thread; "
          f"load average {out['load_average_start'][0]:.2f} -> {out['load_average_end'][0]:.2f}")
    print()
    print("| path | batch | p50 ms | p99 ms | round p50s ms | ratio to eager | target |")
    print("|---|---:|---:|---:|---|---:|---|")
    for B, r in out["batches"].items():
        for k, v in r["paths"].items():
            target = ""
            if k in ("eager", "torchscript trace + freeze", "torch.compile"):
                tgt = out["targets_ms"].get(B)
                target = "" if tgt is None else f"<= {tgt} ms: {'met' if v['p50_ms'] <= tgt else 'missed'}"
            rp = " / ".join(f"{t:.2f}" for t in v["round_p50_ms"])
            print(f"| {k} | {B} | {v['p50_ms']:.2f} | {v['p99_ms']:.2f} | {rp} | x{v['ratio_to_eager']:.2f} | "
                  f"{target} |")
    for B, r in out["batches"].items():
        print(f"\nbatch {B}:")
        for k in ("torchscript_trace", "torch_compile", "onnxruntime"):
            v = r[k]
            if "error" in v:
                print(f"  {k}: {v['error']}")
            else:
                print(f"  {k}: built in {v['build_s']:.1f} s, max |output - eager| {v['max_abs_diff']:.2e}")
        print(f"  first formulation, same weights: max |output - eager| {r['first_formulation_max_abs_diff']:.2e}")
        print("  eager parts p50: " + ", ".join(f"{k} {v:.2f} ms" for k, v in r["eager_parts"].items()))
        m = r["memory"]
        if "error" in m:
            print(f"  memory: {m['error']}")
        else:
            steady = m.get("steady_tick_peak_delta_mib")
            print(f"  memory: peak RSS over the RSS before: first tick +{m['first_tick_peak_delta_mib']:.1f} MiB "
                  f"(one-time set-up included), steady ticks "
                  f"{'n/a' if steady is None else f'+{steady:.2f} MiB'}; process RSS {m['rss_mib']:.0f} MiB")
        prof = r["profile_eager"]
        print(f"  profile, eager tick (self CPU {prof['self_cpu_ms_per_tick_total']:.2f} ms per tick under "
              "the profiler):")
        for row in prof["top_ops"][:8]:
            print(f"    {row['op']:<28} {row['self_ms_per_tick']:7.3f} ms  {100 * row['share']:5.1f} %  "
                  f"{row['calls_per_tick']:5.1f} calls")
    emit_json(out, args.json)


if __name__ == "__main__":
    main()
