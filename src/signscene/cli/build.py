"""The ``build`` command: one recording to a ``.signscene`` file, or several as one task each on ``--executor``."""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from signscene.cli.common import (
    add_executor_arguments,
    add_prompts_argument,
    add_recording_arguments,
    add_rosbag_arguments,
    add_vlm_arguments,
    backend_options_from,
    executor_from,
    progress_bar,
    recording_options_from,
    rosbag_options_from,
    vlm_options_from,
)
from signscene.cli.lazy import LazySubcommands
from signscene.cli.options import add_config_option
from signscene.cli.view import add_rerun_argument

if TYPE_CHECKING:
    from signscene.build import BuildConfig

__all__ = ["add_build_parser"]


def add_build_parser(sub: LazySubcommands) -> None:
    """Register ``build`` on the ``signscene`` subcommands (backend and frame options from :class:`BuildConfig`)."""
    sub.add_parser(
        "build",
        help="build a SignScene (.signscene) from a scenario",
        description=(
            "Run perception on a scenario's frames and fuse signs (6-DoF pose, best views, cues), "
            "navigational structures (oriented boxes) and traversable paths (voxels) into one .signscene file."
        ),
        epilog="Examples: signscene build data/E1/S1 --out s1.signscene --json;  signscene build data/E*/S* --out scenes "
               "--jobs 4 --executor ray:auto",
        arguments=_add_build_arguments,
    )


def _add_build_arguments(build: argparse.ArgumentParser) -> None:
    from signscene.fuse.keyframes import KeyframeConfig
    from signscene.pipeline.config import BuildConfig

    build.add_argument("scenario", nargs="+",
                       help="scenario folder (SiGNgapore layout), ROS 1 .bag file, rosbag2 folder, Record3D .r3d file (or "
                            "its unzipped folder) or TUM RGB-D folder; several: one task each on --executor")
    build.add_argument("--out", required=True,
                       help="output .signscene file; with several inputs a folder that gets NAME.signscene per input "
                            "(NAME the input's name, or PARENT_NAME such as E1_S1 where names repeat)")
    for name in ("signs", "structures", "paths", "depth", "masks"):
        add_config_option(build, BuildConfig, name)
    build.add_argument(
        "--models-dir", default=None,
        help="folder of local model folders for the [models] backends (default: $SIGNSCENE_MODELS); see README",
    )
    build.add_argument(
        "--backend-option", action="append", metavar="ROLE.OPTION=VALUE",
        help="extra backend option (JSON or text), repeatable, e.g. structures.thresholds=stairs=0.4,lift=0.25",
    )
    build.add_argument("--parser", default="offline", help="sign parser: offline, vlm, agrawal, reasonnav, none (default: offline)")
    add_prompts_argument(build)
    add_config_option(build, BuildConfig, "stride")
    add_config_option(build, KeyframeConfig, "enabled", "--no-keyframes")
    build.add_argument("--camera-convention", choices=["opencv", "opengl"], default="opencv", help="camera axes of the stored poses")
    build.add_argument("--json", action="store_true",
                       help="print the summary as one JSON object (several inputs: a list, with input, out and error)")
    build.add_argument("--jobs", type=int, default=1, help="with several inputs: parallel workers (default: 1)")
    add_executor_arguments(build)
    add_rerun_argument(build)
    add_vlm_arguments(build)
    add_rosbag_arguments(build)
    add_recording_arguments(build)
    build.set_defaults(func=_cmd_build)


@dataclass(frozen=True, slots=True, kw_only=True)
class _BuildTask:
    """One input of ``build`` with several inputs: what a worker needs to build and save its scene."""

    source: str
    out: str
    open_options: dict[str, Any]
    config: BuildConfig
    parser: tuple[str, str | None, str, str] | None
    """(parser name, VLM spec, VLM options as JSON, prompt set), None for ``--parser none``."""
    strict: bool


def _build_one(task: _BuildTask) -> dict[str, Any]:
    """Build and save one scene; its summary, or ``{"error": ...}`` for a data or configuration problem."""
    from signscene.build import build_scene
    from signscene.errors import SignSceneError
    from signscene.io.rosbag import open_sequence
    from signscene.parallel import worker_cache
    from signscene.signs.understand import make_scene_parser

    head = {"input": task.source, "out": task.out}
    try:
        scenario = open_sequence(task.source, **task.open_options)
        parse_signs = None
        if task.parser is not None:
            name, vlm, options, prompts = task.parser
            parse_signs = worker_cache(("build", task.parser), lambda: make_scene_parser(
                name, vlm_spec=vlm, vlm_options=json.loads(options), prompts=prompts))
        scene = build_scene(scenario, task.config, parse_signs=parse_signs, strict=task.strict)
        scene.save(task.out)
    except SignSceneError as exc:
        return {**head, "error": str(exc)}
    return {**head, **scene.summary()}


def _output_names(sources: list[str]) -> list[str]:
    """A ``.signscene`` file name per input: its name (``S1``), or ``parent_name`` (``E1_S1``) where names repeat."""
    from signscene.errors import ConfigError

    paths = [Path(s.rstrip("/")) for s in sources]
    for name in (lambda p: p.stem, lambda p: f"{p.parent.name}_{p.stem}"):
        names = [name(p) for p in paths]
        if len(set(names)) == len(names):
            return [f"{n}.signscene" for n in names]
    raise ConfigError("two inputs would get the same output name (the same folder and file name twice?); "
                      "build them in separate runs")


def _build_many(args: argparse.Namespace, config: BuildConfig, prompts: str) -> int:
    """``build`` with several inputs: one task per input on ``--executor``, each scene saved as ``--out``/NAME.signscene."""
    from signscene.errors import ConfigError
    from signscene.parallel import TaskFailure, ordered_map

    if args.rerun:
        raise ConfigError("--rerun shows one build; give one input with it")
    out = Path(args.out)
    if out.suffix == ".signscene":
        raise ConfigError(f"with several inputs --out is a folder for their scenes, got the file name {args.out}")
    out.mkdir(parents=True, exist_ok=True)
    open_options = dict(camera_convention=args.camera_convention, strict=args.strict,
                        bad_poses="raise" if args.strict else "skip", **rosbag_options_from(args),
                        **recording_options_from(args))
    parser = None if args.parser == "none" else (args.parser, args.vlm, json.dumps(vlm_options_from(args), sort_keys=True),
                                                 args.prompts)
    work = [_BuildTask(source=src, out=str(out / name), open_options=open_options, config=config, parser=parser,
                       strict=args.strict) for src, name in zip(args.scenario, _output_names(args.scenario), strict=True)]
    results: list[dict[str, Any]] = []
    with progress_bar(len(work), "build", args.quiet or args.json, unit="recording", leave=True) as bar:
        for result in ordered_map(_build_one, work, args.jobs, executor=executor_from(args)):
            if isinstance(result, TaskFailure):
                task = work[result.index]
                result = {"input": task.source, "out": task.out, "error": result.message}
            if "error" not in result:
                result["sign_parser"] = {"parser": args.parser, "prompts": prompts}
            results.append(result)
            bar.update(1)
    failed = [r for r in results if "error" in r]
    if args.json:
        print(json.dumps(results, indent=2))
        return 1 if failed else 0
    for r in results:
        if "error" in r:
            print(f"failed {r['input']}: {r['error']}", file=sys.stderr)
        else:
            print(f"built {r['out']} from {r['frames']} frames of {r['input']}: {len(r['signs'])} sign(s), "
                  f"{len(r['structures'])} structure(s), {r['path_voxels']} path voxels")
    print(f"{len(results) - len(failed)} of {len(results)} scene(s) built in {out}"
          + (f"; {len(failed)} failed" if failed else ""))
    return 1 if failed else 0


def _cmd_build(args: argparse.Namespace) -> int:
    from signscene.build import BuildConfig, build_scene, resolve_structures
    from signscene.fuse.keyframes import KeyframeConfig
    from signscene.io.rosbag import open_sequence

    structures = resolve_structures(args.structures)
    chosen = {"signs": args.signs, "structures": structures, "paths": args.paths, "depth": args.depth, "masks": args.masks}
    config = BuildConfig(
        signs=args.signs, structures=structures, paths=args.paths, depth=args.depth, masks=args.masks, stride=args.stride,
        keyframes=KeyframeConfig(enabled=args.keyframes),
        backend_options=backend_options_from(args, chosen),
    )
    if len(args.scenario) > 1:
        from signscene.signs.understand import prompt_set_used

        prompts = "none" if args.parser == "none" else prompt_set_used(args.parser, vlm_spec=args.vlm, prompts=args.prompts)
        return _build_many(args, config, prompts)
    scenario = open_sequence(
        args.scenario[0], camera_convention=args.camera_convention, strict=args.strict, bad_poses="raise" if args.strict else "skip",
        **rosbag_options_from(args), **recording_options_from(args),
    )
    parse_signs = None
    prompts = "none"
    if args.parser != "none":
        from signscene.signs.understand import make_scene_parser, prompt_set_used

        prompts = prompt_set_used(args.parser, vlm_spec=args.vlm, prompts=args.prompts)
        parse_signs = make_scene_parser(args.parser, vlm_spec=args.vlm, vlm_options=vlm_options_from(args), prompts=args.prompts)
    frames = len(range(0, len(scenario), args.stride))
    viz = None
    if args.rerun:
        from signscene.cli.view import open_viz
        from signscene.viz.rerun_log import LoggedFrames

        viz = open_viz(args.rerun)
        viz.log_trajectory(scenario.world_from_camera[:: args.stride])
    with progress_bar(frames, "build", args.quiet or args.json) as bar:
        source = scenario if viz is None else LoggedFrames(scenario, viz)
        scene = build_scene(source, config, parse_signs=parse_signs, on_frame=lambda n: bar.update(1), strict=args.strict)
    scene.save(args.out)
    if viz is not None:
        viz.log_scene(scene)
        viz.close()
    summary = scene.summary()
    summary["sign_parser"] = {"parser": args.parser, "prompts": prompts}
    if args.json:
        print(json.dumps(summary, indent=2))
        return 0
    print(f"built {args.out} from {summary['frames']} frames of {scenario.root}")
    keyframes = scene.provenance.get("keyframes") or {}
    if keyframes.get("enabled"):
        print(f"  keyframes: {keyframes['keyframes']} of {keyframes['frames']} frames ran every backend; "
              f"{keyframes['tracked_frames']} tracked the fused boards ({keyframes['deferred_blurred']} deferred for blur)")
    print(f"  sign parser: {args.parser} (prompt set {prompts})")
    oracle = summary["oracle"]
    print("  backends: " + ", ".join(f"{k}={v}" for k, v in summary["backends"].items())
          + (f"; simulator truth (oracle): {', '.join(oracle)}" if oracle else "; perception only"))
    for sign in summary["signs"]:
        cues = ", ".join(f"{c['location']} -> {c['instruction']}" for c in sign["cues"]) or "no cues"
        print(f"  sign {sign['id']} at {sign['position']} facing {sign['normal']}, {sign['observations']} obs: {cues}")
    for st in summary["structures"]:
        print(f"  {st['class']} {st['id']} at {st['center']} size {st['size']} yaw {st['yaw']:.2f} score {st['score']:.2f}")
    print(f"  {summary['path_voxels']} path voxels")
    if summary["skipped"]:
        print("  skipped: " + ", ".join(f"{k} x{v}" for k, v in summary["skipped"].items()))
    return 0
