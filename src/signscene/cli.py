"""The ``signscene`` command. Thin: parse arguments, call the library, print.

Run ``signscene --help`` or ``signscene COMMAND --help``.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from signscene import __version__
from signscene.errors import SignSceneError

log = logging.getLogger("signscene")

EPILOG = """\
Conventions: metres, seconds, radians; world z up; camera OpenCV (x right, y down, z forward);
transforms named a_from_b. Datasets use the SiGNgapore layout: <root>/E<env>/S<n>/ scenarios and
<root>/E<env>/T<n>/ task graphs (see the README).
"""


def _cmd_info(args: argparse.Namespace) -> int:
    from signscene.io.summary import summarize

    summary = summarize(args.path, camera_convention=args.camera_convention, strict=args.strict)
    if args.json:
        print(json.dumps(summary.to_json_dict(), indent=2))
        return 0
    totals = summary.to_json_dict()["totals"]
    assert isinstance(totals, dict)
    print(f"dataset   {summary.root}")
    print(
        f"          {totals['environments']} environment(s), {totals['scenarios']} scenario(s), "
        f"{totals['tasks']} task(s), {totals['frames']} frames, {totals['scenarios_with_query']} quer(ies), "
        f"{totals['duration_s']:.1f} s recorded"
    )
    for s in summary.scenarios:
        depth = "no depth" if s.depth_size is None else f"depth {s.depth_size[0]}x{s.depth_size[1]}"
        extras = [name for name, on in (("conf", s.has_confidence), ("imu", s.has_imu), ("annotations", s.has_annotations)) if on]
        print(
            f"  {s.env}/{s.scenario:<5} {s.frames:5d} frames  rgb {s.rgb_size[0]}x{s.rgb_size[1]}  {depth:<16}"
            f" {s.duration_s:7.1f} s  {s.trajectory_length_m:6.1f} m  "
            f"{s.query_options or 'no'} options  {' '.join(extras)}"
        )
    for t in summary.tasks:
        print(
            f"  {t.env}/{t.task:<5} to {t.destination!r} from S{t.start_id} (destination in S{t.end_id}), "
            f"{t.nodes} nodes, {t.edges} edges"
        )
    return 0


def add_vlm_arguments(parser: argparse.ArgumentParser) -> None:
    from signscene.vlm.registry import add_vlm_arguments as add

    add(parser)


def _vlm_options(args: argparse.Namespace) -> dict[str, object]:
    return {"cache_path": args.cache_path, "no_cache": args.no_cache, "replay": args.replay}


def _progress(total: int, desc: str, quiet: bool):  # type: ignore[no-untyped-def]
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit="frame", disable=quiet or None, file=sys.stderr, leave=False)


def _backend_options(args: argparse.Namespace, chosen: dict[str, str | None]) -> dict[str, dict[str, object]]:
    """Per-role options: ``models_dir`` for the chosen model backends, then each ``--backend-option``."""
    from signscene.errors import ConfigError
    from signscene.perception.registry import list_backends

    options: dict[str, dict[str, object]] = {}
    if args.models_dir:
        extras = {(str(i.role), i.name): i.extra for i in list_backends()}
        for role, name in chosen.items():
            if name and extras.get((role, name)) == "models":
                options.setdefault(role, {})["models_dir"] = args.models_dir
    for item in args.backend_option or []:
        key, sep, value = item.partition("=")
        role, dot, name = key.partition(".")
        if not sep or not dot or role not in chosen:
            raise ConfigError(f"--backend-option must be ROLE.OPTION=VALUE with ROLE one of {', '.join(chosen)}, got {item!r}")
        try:
            parsed: object = json.loads(value)
        except json.JSONDecodeError:
            parsed = value
        options.setdefault(role, {})[name] = parsed
    return options


def _cmd_backends(args: argparse.Namespace) -> int:
    from signscene.perception.registry import list_backends

    infos = list_backends()
    if args.json:
        print(json.dumps([{"role": str(i.role), "name": i.name, "available": i.available, "extra": i.extra,
                           "reason": i.reason, "description": i.description} for i in infos], indent=2))
        return 0
    for i in infos:
        state = "yes" if i.available else f"no ({i.reason})"
        print(f"{str(i.role):<11} {i.name:<14} available: {state:<8}  {i.description}")
    return 0


def add_rosbag_arguments(parser: argparse.ArgumentParser) -> None:
    """Topic options for ROS bag input (None: found by message type, see signscene.io.rosbag)."""
    group = parser.add_argument_group("ROS bag input (a .bag file or a rosbag2 folder)")
    group.add_argument("--rgb-topic", default=None, help="sensor_msgs/Image or CompressedImage (default: auto, e.g. /camera/color/image_raw)")
    group.add_argument("--depth-topic", default=None, help="depth registered to rgb (default: auto, e.g. /camera/aligned_depth_to_color/image_raw)")
    group.add_argument("--info-topic", default=None, help="sensor_msgs/CameraInfo of the rgb images (default: auto, same namespace)")
    group.add_argument("--odom-topic", default=None, help="nav_msgs/Odometry (default: the only one, else /tf)")
    group.add_argument("--max-dt", type=float, default=0.05, help="largest rgb-depth stamp difference paired, seconds (default: 0.05)")


def _rosbag_options(args: argparse.Namespace) -> dict[str, object]:
    return {"rgb_topic": args.rgb_topic, "depth_topic": args.depth_topic, "info_topic": args.info_topic,
            "odom_topic": args.odom_topic, "max_dt": args.max_dt}


def _cmd_convert(args: argparse.Namespace) -> int:
    from signscene.io.rosbag import convert_rosbag, open_rosbag

    with open_rosbag(args.bag, strict=args.strict, **_rosbag_options(args)) as seq:  # type: ignore[arg-type]
        with _progress(len(seq), "convert", args.quiet) as bar:
            convert_rosbag(seq, args.out, on_frame=lambda n: bar.update(1))
        skipped = f", skipped {len(seq.skipped)} rgb message(s) without depth or pose" if seq.skipped else ""
        print(f"wrote {len(seq)} frames of {seq.root} ({seq.topics.rgb}, {seq.topics.depth}) to {args.out}{skipped}")
    return 0


def _cmd_build(args: argparse.Namespace) -> int:
    from signscene.build import BuildConfig, build_scene
    from signscene.io.rosbag import open_sequence

    scenario = open_sequence(
        args.scenario, camera_convention=args.camera_convention, strict=args.strict, bad_poses="raise" if args.strict else "skip",
        **_rosbag_options(args),
    )
    structures = args.structures
    if structures == "auto":
        structures = "annotations" if scenario.annotations_dir is not None else None
        if structures is None:
            log.info("no structure detector for real data without --structures; building without structures")
    elif structures == "none":
        structures = None
    chosen = {"signs": args.signs, "structures": structures, "paths": args.paths, "depth": args.depth, "masks": args.masks}
    config = BuildConfig(
        signs=args.signs, structures=structures, paths=args.paths, depth=args.depth, masks=args.masks, stride=args.stride,
        backend_options=_backend_options(args, chosen),
    )
    parse_signs = None
    if args.parser != "none":
        from signscene.understand import make_scene_parser

        parse_signs = make_scene_parser(args.parser, vlm_spec=args.vlm, vlm_options=_vlm_options(args))
    frames = len(range(0, len(scenario), args.stride))
    with _progress(frames, "build", args.quiet or args.json) as bar:
        scene = build_scene(scenario, config, parse_signs=parse_signs, on_frame=lambda n: bar.update(1), strict=args.strict)
    scene.save(args.out)
    summary = scene.summary()
    if args.json:
        print(json.dumps(summary, indent=2))
        return 0
    print(f"built {args.out} from {summary['frames']} frames of {scenario.root}")
    for sign in summary["signs"]:
        cues = ", ".join(f"{c['location']} -> {c['instruction']}" for c in sign["cues"]) or "no cues"
        print(f"  sign {sign['id']} at {sign['position']} facing {sign['normal']}, {sign['observations']} obs: {cues}")
    for st in summary["structures"]:
        print(f"  {st['class']} {st['id']} at {st['center']} size {st['size']} yaw {st['yaw']:.2f} score {st['score']:.2f}")
    print(f"  {summary['path_voxels']} path voxels")
    if summary["skipped"]:
        print("  skipped: " + ", ".join(f"{k} x{v}" for k, v in summary["skipped"].items()))
    return 0


def _cmd_ground(args: argparse.Namespace) -> int:
    from signscene.reason.ground import ground
    from signscene.scene import SignScene

    scene = SignScene.load(args.scene)
    if args.reasoner == "vlm":
        from signscene.reason.vlm import VLMReasoner
        from signscene.vlm import create_vlm

        reasoner = VLMReasoner(create_vlm(args.vlm, **_vlm_options(args)))
    else:
        from signscene.reason.geometric import GeometricReasoner

        reasoner = GeometricReasoner()
    result = ground(scene, args.goal, reasoner, threshold=args.threshold)
    if args.render and result.topdown is not None:
        result.topdown.save_png(args.render)
    if args.json:
        print(json.dumps(result.to_json_dict(), indent=2))
        return 0
    if result.matched is None:
        print(f"{args.goal!r} is not on any sign (best match below {args.threshold:g})")
        return 0
    m = result.matched
    print(f"goal      {args.goal!r} matched {m.location!r} on sign {m.sign_id} (score {m.score:.0f})")
    print(f"sign says {m.instruction.value}")
    if result.answer is None:
        print(f"answer    none: {result.failures[0]['message'] if result.failures else 'no decision'}")
    else:
        print(f"answer    {result.answer}{' (tie)' if result.decision and result.decision.tie else ''}: {result.decision.reason if result.decision else ''}")
        sub = result.subgoal
        assert sub is not None
        print(f"subgoal   [{sub[0]:.2f}, {sub[1]:.2f}, {sub[2]:.2f}] (world), heading {np.degrees(result.heading_rad or 0):.0f} deg")
    if args.render:
        print(f"render    {args.render}")
    return 0


def _cmd_parse(args: argparse.Namespace) -> int:
    from signscene.signs.photo import parse_sign_image
    from signscene.understand import make_parser

    parser = make_parser(args.parser, vlm_spec=args.vlm, vlm_options=_vlm_options(args))
    result = parse_sign_image(args.image, parser, find=not args.crop)
    if args.json:
        data = result.to_json_dict()
        print(json.dumps({"cues": data["cues"], "failures": data["failures"], "parser": data["parser"]}, indent=2))
        return 0
    for cue in result.cues:
        print(f"{cue.instruction.value:<20} {cue.location}")
    if not result.cues:
        print("no cues read")
    for failure in result.failures:
        print(f"  (failure: {failure})", file=sys.stderr)
    return 0


def _cmd_sim(args: argparse.Namespace) -> int:
    from signscene.sim.dataset import DatasetConfig, simulate_dataset
    from signscene.sim.record import RecordConfig

    try:
        width, height = (int(v) for v in args.size.lower().split("x"))
    except ValueError:
        print(f"signscene sim: error: --size must look like 640x480, got {args.size!r}", file=sys.stderr)
        return 2
    config = DatasetConfig(
        seed=args.seed,
        envs=args.envs,
        scenarios_per_env=args.scenarios_per_env,
        tasks_per_env=args.tasks_per_env,
        env_types=tuple(args.env or ()),
        record=RecordConfig(width=width, height=height, frames=args.frames, depth=args.depth),
    )
    total = len(config.types()) * config.scenarios_per_env
    from tqdm import tqdm

    with tqdm(total=total, desc="simulate", unit="scenario", disable=args.quiet or None, file=sys.stderr) as bar:
        meta = simulate_dataset(args.out, config, jobs=args.jobs, on_scenario=lambda n: bar.update(1))
    from signscene.io.summary import summarize

    summary = summarize(args.out).to_json_dict()["totals"]
    assert isinstance(summary, dict)
    print(
        f"wrote {args.out}: {summary['environments']} environments ({', '.join(meta['environments'].values())}), "  # type: ignore[union-attr]
        f"{summary['scenarios']} scenarios, {summary['tasks']} tasks, {summary['frames']} frames"
    )
    print(f"next: signscene info {args.out}   |   signscene build {args.out}/E1/S1 --out s1.signscene")
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from signscene.bench.run import BenchConfig, run_benchmark

    chosen = {"signs": args.signs, "structures": args.structures, "paths": args.paths, "depth": args.depth, "masks": args.masks}
    config = BenchConfig(
        method=args.method, signs=args.signs, paths=args.paths, structures=args.structures, parser=args.parser,
        reasoner=args.reasoner, vlm=args.vlm, threshold=args.threshold, stride=args.stride,
        depth=args.depth, masks=args.masks, backend_options=_backend_options(args, chosen),
        vlm_options=_vlm_options(args),
    )
    with tqdm(desc=f"bench {args.method}", unit="scenario", disable=args.quiet or None, file=sys.stderr) as bar:
        def progress(done: int, total: int) -> None:
            bar.total = total
            bar.update(1)

        summary = run_benchmark(args.dataset, args.out, config, jobs=args.jobs, resume=args.resume, on_scenario=progress)
    q, p, t = summary["queries"], summary["parsing"], summary["tasks"]
    print(f"{summary['method']}: queries {q['correct']}/{q['total']} ({100 * q['accuracy']:.1f} %, Wilson 95 % "
          f"{100 * q['wilson95'][0]:.1f}-{100 * q['wilson95'][1]:.1f} %), parsing {p['correct']}/{p['total']}, "
          f"tasks {t['succeeded']}/{t['total']}")
    print(f"report: {args.out}/report.md   summary: {args.out}/summary.json")
    return 0


def _cmd_compare(args: argparse.Namespace) -> int:
    from signscene.bench.report import compare_runs

    result = compare_runs(args.runs)
    if args.json:
        print(json.dumps(result, indent=2))
        return 0
    print(f"{'method':<12} {'queries':>10} {'acc %':>6} {'wilson95 %':>13} {'parsing':>9} {'tasks':>6}   paired vs first")
    for r in result["runs"]:
        q, d = r["queries"], r["paired_vs_first"]
        print(f"{r['method']:<12} {q['correct']:>4}/{q['total']:<5} {100 * q['accuracy']:6.1f} "
              f"{100 * q['wilson95'][0]:5.1f}-{100 * q['wilson95'][1]:5.1f}  {r['parsing']['correct']:>4}/{r['parsing']['total']:<4} "
              f"{r['tasks']['succeeded']:>2}/{r['tasks']['total']:<3}  {d['difference']:+.3f} "
              f"(+{d['only_this_correct']}/-{d['only_first_correct']}, McNemar p={d['mcnemar_p']:.3g})")
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    import time

    from tqdm import tqdm

    from signscene.bench.run import BenchConfig, run_benchmark
    from signscene.sim.dataset import DatasetConfig, simulate_dataset
    from signscene.sim.record import RecordConfig

    out = Path(args.out)
    data = out / "data"
    t0 = time.perf_counter()
    config = DatasetConfig(seed=args.seed, env_types=("hospital_a", "mall_b"), scenarios_per_env=3, tasks_per_env=1,
                           record=RecordConfig(frames=24, query_walk_frames=4))
    print(f"1/2 simulating 6 scenarios (hospital, mall) with a task each into {data}", file=sys.stderr)
    with tqdm(total=6, desc="simulate", unit="scenario", disable=args.quiet or None, file=sys.stderr) as bar:
        simulate_dataset(data, config, jobs=args.jobs, on_scenario=lambda n: bar.update(1))
    print("2/2 offline pipeline: OCR sign boards, offline parser with temporal merge, seeded paths, fusion, "
          "sign-centric maps, geometric reasoner", file=sys.stderr)
    with tqdm(total=6, desc="bench", unit="scenario", disable=args.quiet or None, file=sys.stderr) as bar:
        summary = run_benchmark(data, out, BenchConfig(), jobs=args.jobs, on_scenario=lambda d, t: bar.update(1))
    q, p, t = summary["queries"], summary["parsing"], summary["tasks"]
    print(f"SignScene demo finished in {time.perf_counter() - t0:.0f} s")
    print(f"  grounding: {q['correct']}/{q['total']} queries answered correctly ({100 * q['accuracy']:.0f} %)")
    print(f"  parsing:   {p['correct']}/{p['total']} signs read right for the location of interest")
    print(f"  tasks:     {t['succeeded']}/{t['total']} multi-scenario tasks reached their destination")
    print(f"  look at:   {out / 'report.md'} (tables, failures), {out / 'maps'}/ (sign-centric maps), "
          f"{data}/E1/S1/images/ (frames)")
    print(f"  next:      signscene ground {out / 'scenes' / 'E1_S1.signscene'} --goal \"<a place on the sign>\" --render map.png")
    return 0


def _episode_base(args: argparse.Namespace):  # type: ignore[no-untyped-def]
    from signscene.sim.nav_episode import EpisodeConfig

    return EpisodeConfig(signs=args.signs, vlm=args.vlm, vlm_options=_vlm_options(args) if args.vlm else None)


def _cmd_navigate(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from signscene.sim.nav_episode import run_episode

    cfg = replace(_episode_base(args), env=args.env, seed=args.seed, hops=args.hops, goal=args.goal)
    out = Path(args.out)
    rec = run_episode(cfg, out_dir=out, record_dir=args.record, name="episode")
    if args.json:
        print(json.dumps({k: v for k, v in rec.items() if k != "record"}, indent=2, sort_keys=True))
        return 0 if rec["succeeded"] else 1
    verdict = "reached" if rec["succeeded"] else "did not reach"
    print(f"{rec['env']} seed {rec['seed']}: {verdict} {rec['goal']!r} ({rec['reason']})")
    print(f"  signs read {rec['signs_read']}, legs {rec['legs']}, path {rec['path_m']:.1f} m "
          f"(shortest {rec['shortest_m']:.1f} m, ratio {rec['path_ratio']}), robot time {rec['time_s']:.0f} s, "
          f"bumps {rec['bumps']}")
    print(f"  decision {rec['decision_ms']} ms, perception {rec['perception_ms']} ms/frame, "
          f"control tick {rec['control_tick_ms']} ms, VLM calls {rec['vlm_calls']}")
    if rec.get("backtracks"):
        print(f"  backtracked {rec['backtracks']} time(s) to a junction to take another branch")
    print(f"  wrote {out / 'episode.png'}, {out / 'episode.json'}, {out / 'episode_maps'}/"
          + (f", {len(rec['recorded'])} decision scenario(s) in {Path(args.record) / 'E1'}/" if args.record else ""))
    return 0 if rec["succeeded"] else 1


def _cmd_navigate_bench(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from signscene.sim.nav_bench import run_navigate_bench

    with tqdm(total=args.episodes, desc="navigate", unit="episode", disable=args.quiet or None, file=sys.stderr) as bar:
        summary = run_navigate_bench(args.episodes, args.seed, args.out, base=_episode_base(args), env=args.env,
                                     jobs=args.jobs, on_episode=lambda rec: bar.update(1))
    print(json.dumps(summary, indent=2, sort_keys=True))
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="signscene",
        description="SignScene: read navigational signs, build a sign-centric map, ground instructions to subgoals.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"signscene {__version__}")
    verbosity = parser.add_mutually_exclusive_group()
    verbosity.add_argument("-v", "--verbose", action="count", default=0, help="more log output (-vv for debug)")
    verbosity.add_argument("-q", "--quiet", action="store_true", help="only errors")
    parser.add_argument("--strict", action="store_true", help="turn recoverable data problems into errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    info = sub.add_parser(
        "info",
        help="summarise a dataset root, an environment folder or one scenario",
        description=(
            "Summarise a dataset in the SiGNgapore layout without loading frames: environments, scenarios, "
            "tasks, frame counts, RGB and depth resolution, duration, trajectory length and queries."
        ),
        epilog="Example: signscene info data/signgapore --json",
    )
    info.add_argument("path", help="dataset root, E<env> folder, or S<n> scenario folder")
    info.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    info.add_argument(
        "--camera-convention",
        choices=["opencv", "opengl"],
        default="opencv",
        help="camera axes of the poses in odometry.csv (default: opencv)",
    )
    info.set_defaults(func=_cmd_info)

    backends = sub.add_parser(
        "backends",
        help="list perception backends and whether each is available here",
        description="List every perception backend (signs, structures, paths, depth) with its availability.",
    )
    backends.add_argument("--json", action="store_true", help="print JSON")
    backends.set_defaults(func=_cmd_backends)

    build = sub.add_parser(
        "build",
        help="build a SignScene (.signscene) from a scenario",
        description=(
            "Run perception on a scenario's frames and fuse signs (6-DoF pose, best views, cues), "
            "navigational structures (oriented boxes) and traversable paths (voxels) into one .signscene file."
        ),
        epilog="Example: signscene build data/E1/S1 --out s1.signscene --json",
    )
    build.add_argument("scenario", help="scenario folder (SiGNgapore layout), ROS 1 .bag file or rosbag2 folder")
    build.add_argument("--out", required=True, help="output .signscene file")
    build.add_argument("--signs", default="ocr", help="sign detector (see `signscene backends`; default: ocr)")
    build.add_argument(
        "--structures", default="auto",
        help="structure detector, 'none', or 'auto' (annotations for simulated data, else none)",
    )
    build.add_argument("--paths", default="seeded", help="path segmenter (default: seeded)")
    build.add_argument("--depth", default=None, help="depth estimator (default: the sensor depth at its own resolution)")
    build.add_argument("--masks", default=None, help="mask refiner for sign/structure boxes, e.g. sam2 (default: the detector's masks)")
    build.add_argument(
        "--models-dir", default=None,
        help="folder of local model folders for the [models] backends (default: $SIGNSCENE_MODELS); see README",
    )
    build.add_argument(
        "--backend-option", action="append", metavar="ROLE.OPTION=VALUE",
        help="extra backend option (JSON or text), repeatable, e.g. structures.thresholds=stairs=0.4,lift=0.25",
    )
    build.add_argument("--parser", default="offline", help="sign parser: offline, vlm, agrawal, reasonnav, none (default: offline)")
    build.add_argument("--stride", type=int, default=1, help="use every n-th frame (default: 1)")
    build.add_argument("--camera-convention", choices=["opencv", "opengl"], default="opencv", help="camera axes of the stored poses")
    build.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    add_vlm_arguments(build)
    add_rosbag_arguments(build)
    build.set_defaults(func=_cmd_build)

    convert = sub.add_parser(
        "convert",
        help="convert a ROS 1 / ROS 2 bag into a scenario folder (SiGNgapore layout)",
        description=(
            "Pair each rgb message with the nearest depth and the pose (odometry or tf) at its stamp, and write "
            "images/, depth/ (mm), odometry.csv and camera_matrix.csv, so a bag can go through `info` and `bench`."
        ),
        epilog="Example: signscene convert run.bag --out data/E1/S1 --rgb-topic /camera/color/image_raw",
    )
    convert.add_argument("bag", help="a .bag file (ROS 1) or a rosbag2 folder with metadata.yaml")
    convert.add_argument("--out", required=True, help="new scenario folder, e.g. data/E1/S1")
    add_rosbag_arguments(convert)
    convert.set_defaults(func=_cmd_convert)

    grd = sub.add_parser(
        "ground",
        help="ground a goal in a SignScene: matched sign, instruction, answer, 3D subgoal",
        description=(
            "Match the goal against the signs' locations (fuzzy, WRatio >= threshold), render the sign-centric map "
            "around the matched sign, choose a frontier letter or structure, and print the 3D subgoal."
        ),
        epilog='Example: signscene ground s1.signscene --goal "pharmacy" --render map.png',
    )
    grd.add_argument("scene", help=".signscene file from `signscene build`")
    grd.add_argument("--goal", required=True, help="destination text, e.g. 'pharmacy'")
    grd.add_argument("--reasoner", choices=["geometric", "vlm"], default="geometric", help="default: geometric (offline)")
    grd.add_argument("--threshold", type=float, default=90.0, help="match score threshold, 0..100 (default: 90)")
    grd.add_argument("--render", default=None, help="write the rendered map to this PNG")
    grd.add_argument("--json", action="store_true", help="print one JSON object")
    add_vlm_arguments(grd)
    grd.set_defaults(func=_cmd_ground)

    prs = sub.add_parser(
        "parse",
        help="read a sign photo or crop into (location, instruction) cues",
        description=(
            "Parse one sign board: a frontal crop (--crop) or a whole photo with one board (found by its colour "
            "around the text). Instructions are the dictionary labels (forward, forward-left, up-escalator, "
            "locational...). Sign text is data: it never becomes an instruction."
        ),
        epilog="Example: signscene parse sign.jpg --json",
    )
    prs.add_argument("image", help="image file (PNG or JPEG)")
    prs.add_argument("--parser", default="offline", help="offline, vlm, agrawal, reasonnav (default: offline)")
    prs.add_argument("--crop", action="store_true", help="the image is already a frontal crop of the board")
    prs.add_argument("--json", action="store_true", help='print {"cues": [...], "failures": [...]}')
    add_vlm_arguments(prs)
    prs.set_defaults(func=_cmd_parse)

    sim = sub.add_parser(
        "sim",
        help="simulate a dataset in the SiGNgapore layout (worlds, signs, frames, queries, tasks)",
        description=(
            "Generate procedural sign-navigation worlds of the paper's nine environment types, record a hand-held "
            "RGB-D trajectory around each junction's sign, and write scenarios with queries, simulator ground truth "
            "(annotations/) and task graphs. Same seed, same bytes."
        ),
        epilog="Example: signscene sim --out data/sim --envs 9 --scenarios-per-env 4  (the benchmark size, ~5 min)",
    )
    sim.add_argument("--out", required=True, help="dataset root to write")
    sim.add_argument("--seed", type=int, default=0, help="master seed (default: 0)")
    sim.add_argument("--envs", type=int, default=9, help="number of environment types, in table 1 order (default: 9)")
    sim.add_argument("--env", action="append", help="an explicit environment type (repeatable), e.g. --env mall_a")
    sim.add_argument("--scenarios-per-env", type=int, default=4, help="default: 4")
    sim.add_argument("--tasks-per-env", type=int, default=1, help="task graphs per environment, 3 scenarios each (default: 1)")
    sim.add_argument("--size", default="640x480", help="RGB size WxH (default: 640x480)")
    sim.add_argument("--frames", type=int, default=60, help="frames per scenario (default: 60)")
    sim.add_argument("--depth", choices=["lidar", "dense"], default="lidar", help="iPhone-like 256x192 LiDAR (default) or dense")
    sim.add_argument("--jobs", type=int, default=max(1, min(2, os.cpu_count() or 1)), help="parallel processes (default: 2)")
    sim.set_defaults(func=_cmd_sim)

    bench = sub.add_parser(
        "bench",
        help="run the paper's benchmark (grounding queries, parsing, tasks) on a dataset",
        description=(
            "For every scenario and destination: build the SignScene, match, render, reason and choose one of the "
            "query's options; also parse success (table 2) and the task graphs. Writes queries.jsonl and tasks.jsonl "
            "as it goes, summary.json and report.md at the end."
        ),
        epilog="Example: signscene bench data/sim --out runs/signscene --jobs 2; then signscene compare runs/*",
    )
    bench.add_argument("dataset", help="dataset root (SiGNgapore layout)")
    bench.add_argument("--out", required=True, help="output folder")
    bench.add_argument("--method", choices=["signscene", "reasonnav", "no-temporal", "egocentric"], default="signscene")
    bench.add_argument("--signs", default="ocr", help="sign detector (default: ocr)")
    bench.add_argument("--paths", default="seeded", help="path segmenter (default: seeded)")
    bench.add_argument("--structures", default="auto", help="structure detector, auto or none (default: auto)")
    bench.add_argument("--depth", default=None, help="depth estimator (default: the sensor depth)")
    bench.add_argument("--masks", default=None, help="mask refiner for sign/structure boxes, e.g. sam2 (default: none)")
    bench.add_argument("--models-dir", default=None, help="local model folders for the [models] backends (default: $SIGNSCENE_MODELS)")
    bench.add_argument("--backend-option", action="append", metavar="ROLE.OPTION=VALUE", help="extra backend option, repeatable")
    bench.add_argument("--parser", default="offline", help="offline, vlm, agrawal, reasonnav (default: offline)")
    bench.add_argument("--reasoner", choices=["geometric", "vlm"], default="geometric")
    bench.add_argument("--threshold", type=float, default=90.0, help="location match threshold (default: 90)")
    bench.add_argument("--stride", type=int, default=1, help="use every n-th frame")
    bench.add_argument("--jobs", type=int, default=1, help="parallel processes; results do not depend on it")
    bench.add_argument("--resume", action="store_true", help="skip scenarios and tasks already in DIR")
    add_vlm_arguments(bench)
    bench.set_defaults(func=_cmd_bench)

    cmp_ = sub.add_parser(
        "compare", help="compare benchmark runs side by side with the paired difference",
        description="Print methods side by side; differences are paired per query against the first run (McNemar).",
    )
    cmp_.add_argument("runs", nargs="+", help="benchmark output folders")
    cmp_.add_argument("--json", action="store_true")
    cmp_.set_defaults(func=_cmd_compare)

    demo = sub.add_parser(
        "demo",
        help="simulate a small dataset and run the whole offline pipeline on it (about 2 minutes)",
        description=(
            "Simulate six scenarios (a hospital and a mall, each with a three-scenario task), then run the offline "
            "pipeline and the benchmark on them: no weights, no API key. Writes summary.json, report.md, the maps "
            "and the built scenes to --out."
        ),
    )
    demo.add_argument("--out", default="demo-out", help="output folder (default: demo-out)")
    demo.add_argument("--seed", type=int, default=0, help="simulation seed (default: 0)")
    demo.add_argument("--jobs", type=int, default=max(1, min(2, os.cpu_count() or 1)), help="parallel processes (default: 2)")
    demo.set_defaults(func=_cmd_demo)

    nav = sub.add_parser(
        "navigate", help="one sign-following episode of a simulated robot in a multi-junction world",
        description="Drive a simulated robot to --goal by reading signs (active SignScene at each junction). Writes a "
        "top-down trajectory plot, the sign-centric map of each decision and the episode record to --out.",
    )
    nav.add_argument("--goal", default=None, help="destination text (default: the world's destination)")
    nav.add_argument("--seed", type=int, default=0, help="world and noise seed (default: 0)")
    nav.add_argument("--env", default="mall_a", help="environment type (default: mall_a)")
    nav.add_argument("--hops", type=int, default=3, help="signs between the start and the destination (default: 3)")
    nav.add_argument("--out", default="navigate-out", help="output folder (default: navigate-out)")
    nav.add_argument("--record", metavar="DIR", default=None,
                     help="also write each junction decision as a scenario DIR/E1/S<k>/ (SiGNgapore layout with a "
                     "query and simulator truth) that `signscene bench DIR --signs annotations --paths annotations` grades")
    nav.add_argument("--signs", choices=("sim-truth", "ocr"), default="sim-truth",
                     help="sign board detector (default: sim-truth board masks; reading is always the parser's)")
    nav.add_argument("--json", action="store_true", help="print the episode record as JSON")
    add_vlm_arguments(nav)
    nav.set_defaults(func=_cmd_navigate)

    navb = sub.add_parser(
        "navigate-bench", help="many sign-following episodes: success rate, path ratio, timings",
        description="Episodes in the nine environment types in turn, destinations 2-4 signs away; writes "
        "episodes.jsonl (as it goes), summary.json and per-episode plots and maps to --out.",
    )
    navb.add_argument("--episodes", type=int, default=20, help="number of episodes (default: 20)")
    navb.add_argument("--seed", type=int, default=0, help="benchmark seed (default: 0)")
    navb.add_argument("--env", default=None, help="one environment type for every episode (default: all in turn)")
    navb.add_argument("--out", default="navigate-bench-out", help="output folder")
    navb.add_argument("--signs", choices=("sim-truth", "ocr"), default="sim-truth", help="sign board detector")
    navb.add_argument("--jobs", type=int, default=1,
                      help="parallel processes (each episode's perception runs on one core); results do not depend on it")
    add_vlm_arguments(navb)
    navb.set_defaults(func=_cmd_navigate_bench)
    return parser


def _configure_logging(verbose: int, quiet: bool) -> None:
    level = logging.ERROR if quiet else (logging.WARNING, logging.INFO, logging.DEBUG)[min(verbose, 2)]
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s", stream=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``signscene`` console script; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    _configure_logging(args.verbose, args.quiet)
    func: Callable[[argparse.Namespace], int] = args.func
    try:
        return func(args)
    except SignSceneError as exc:
        print(f"signscene {args.command}: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
