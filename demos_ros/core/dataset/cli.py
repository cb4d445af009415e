"""Command line of the dataset: generate and inspect.

    python -m demos_ros.core.dataset generate --out DIR --scenes N --motions-per-scene M --seed S [--workers 2]
        [--prior-checkpoint CKPT_DIR/prior.pt] [--balance-states]
    python -m demos_ros.core.dataset info DIR

``generate`` shows a progress bar per scene, writes ``DIR/manifest.json`` and
prints samples per split and per state, the state mix and the samples per
second; ``--balance-states`` picks each motion's program (lie, sit, auto) so
lying and sitting reach ``dataset.balance_lying`` / ``balance_sitting`` of
the frames where the scenes allow it.  This is
the entry point: it reads the config files (``--config``, default the shipped
``config/*.yaml``) and builds the motion generator, and hands both down typed.
Pictures of a scene with a motion or of a dataset sample:
``python -m demos_ros.core.render`` (:mod:`demos_ros.core.render.cli`).
"""
from __future__ import annotations

import argparse
import json
import logging
import os
import sys
from pathlib import Path
from typing import Iterable, Optional

from demos_ros.core.body.prior import PriorCheckpointError
from demos_ros.core.dataset.config import DatasetConfig
from demos_ros.core.dataset.format import DatasetFormatError, GenerationSetupError
from demos_ros.core.dataset.generate import MOTION_SOURCES, generate_dataset, summary_lines
from demos_ros.core.dataset.reader import DatasetReader
from demos_ros.core.perception import PerceptionConfig
from demos_ros.core.procedural.generator import MotionGenerator
from demos_ros.core.world.config import WorldConfig

log = logging.getLogger("demos_ros.dataset")


def generator_for(source: str, paths: Optional[Iterable[os.PathLike | str]] = None) -> Optional[MotionGenerator]:
    """The motion generator a motion source needs, built from the config files ``paths``
    (None for the synthetic source, which needs none)."""
    return MotionGenerator.from_config(paths) if source == "generator" else None


def _generate(a: argparse.Namespace) -> int:
    overrides = {}
    if a.perception:
        overrides["precompute_perception"] = True
    if a.motion_seconds is not None:
        overrides["motion_seconds"] = a.motion_seconds
    if a.kinds:
        overrides["scene_kinds"] = tuple(a.kinds.split(","))
    if a.prior_checkpoint is not None:
        overrides["prior_checkpoint"] = str(a.prior_checkpoint)
    cfg = DatasetConfig.from_config(a.config, **overrides)
    try:
        manifest = generate_dataset(a.out, a.scenes, a.motions_per_scene, a.seed, a.workers, a.motions, cfg,
                                    WorldConfig.from_config(a.config), PerceptionConfig.from_config(a.config),
                                    generator=generator_for(a.motions, a.config), overwrite=a.overwrite,
                                    progress=not a.quiet, balance_states=a.balance_states)
    except (GenerationSetupError, FileExistsError, PriorCheckpointError) as exc:
        log.error("%s", exc)
        return 2
    for line in summary_lines(manifest):
        print(line)
    print(f"wrote {Path(a.out) / 'index.json'} and manifest.json")
    return 0


def _info(a: argparse.Namespace) -> int:
    try:
        r = DatasetReader(a.dir)
    except DatasetFormatError as exc:
        log.error("%s", exc)
        return 2
    m = r.manifest
    if m is not None:
        for line in summary_lines(m):
            print(line)
    else:
        print(json.dumps(r.index["counts"], indent=1))
    print(f"horizon {r.horizon} frames, stride {r.stride}, {r.fps} FPS, latents {r.has_latent}, "
          f"perception maps {r.has_perception}, {len(r.shards)} shards, {len(r.scenes)} scenes")
    return 0


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python -m demos_ros.core.dataset", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="command", required=True)

    g = sub.add_parser("generate", help="generate N scenes x M motions into a dataset directory")
    g.add_argument("--out", type=Path, required=True, help="dataset directory to create")
    g.add_argument("--scenes", type=int, required=True, help="number of scenes N")
    g.add_argument("--motions-per-scene", type=int, required=True, help="motions M per scene")
    g.add_argument("--seed", type=int, default=0)
    g.add_argument("--workers", type=int, default=2, help="worker processes (1 torch thread each)")
    g.add_argument("--motions", choices=MOTION_SOURCES, default="generator",
                   help="generator: demos_ros.core.procedural; synthetic: kinematic test walks")
    g.add_argument("--perception", action="store_true", help="also store SAP/BEP maps per sample")
    g.add_argument("--motion-seconds", type=float, default=None, help="length of one motion (s)")
    g.add_argument("--kinds", default=None, help="comma-separated scene kinds, e.g. room,hall,street")
    g.add_argument("--prior-checkpoint", type=Path, default=None,
                   help="pose prior (VPoser v2 or `python -m demos_ros.core.train prior` weights): also store "
                        "every frame's theta_p latent (replaces dataset.prior_checkpoint)")
    g.add_argument("--config", type=Path, nargs="*", default=None, help="YAML files (default: config/*.yaml)")
    g.add_argument("--balance-states", action="store_true",
                   help="pick programs so lying and sitting reach dataset.balance_lying / balance_sitting of the "
                        "frames (generator source)")
    g.add_argument("--overwrite", action="store_true", help="replace a dataset already in --out")
    g.add_argument("--quiet", action="store_true", help="no progress bar")
    g.set_defaults(func=_generate)

    i = sub.add_parser("info", help="print what a dataset holds")
    i.add_argument("dir", type=Path)
    i.set_defaults(func=_info)
    return ap


def main(argv=None) -> int:
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    a = build_parser().parse_args(argv)
    return a.func(a)


if __name__ == "__main__":
    sys.exit(main())
