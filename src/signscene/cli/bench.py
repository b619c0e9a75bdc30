"""Simulation and benchmark commands: ``sim``, ``bench``, ``compare``, ``demo``."""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from signscene.bench.methods import METHOD_LABELS
from signscene.cli.common import (
    add_executor_arguments,
    add_prompts_argument,
    add_vlm_arguments,
    backend_options_from,
    executor_from,
    progress_bar,
    vlm_options_from,
)
from signscene.cli.lazy import LazySubcommands
from signscene.cli.options import add_config_option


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
        difficulty=args.difficulty,
    )
    total = len(config.types()) * config.scenarios_per_env
    with progress_bar(total, "simulate", args.quiet, unit="scenario", leave=True) as bar:
        meta = simulate_dataset(args.out, config, jobs=args.jobs, executor=executor_from(args),
                                on_scenario=lambda n: bar.update(1))
    failures = meta.get("failures", [])
    assert isinstance(failures, list)
    for f in failures:
        print(f"signscene sim: {f.get('env')}/{f.get('scenario') or f.get('task')} failed: {f['error']}", file=sys.stderr)
    from signscene.io.summary import summarize

    summary = summarize(args.out).to_json_dict()["totals"]
    assert isinstance(summary, dict)
    print(
        f"wrote {args.out}: {summary['environments']} environments ({', '.join(meta['environments'].values())}), "  # type: ignore[union-attr]
        f"{summary['scenarios']} scenarios, {summary['tasks']} tasks, {summary['frames']} frames, "
        f"difficulty {args.difficulty}"
    )
    if failures:
        print(f"{len(failures)} failure(s), listed in {args.out}/sim.json under 'failures'", file=sys.stderr)
        return 1
    print(f"next: signscene info {args.out}   |   signscene build {args.out}/E1/S1 --out s1.signscene")
    return 0


def _print_summary(summary: dict[str, object]) -> None:
    """The run's headline: accuracy beside chance, per kind, and which stages used truth."""
    from signscene.bench.report import truth_line

    q, p, t = summary["queries"], summary["parsing"], summary["tasks"]
    assert isinstance(q, dict) and isinstance(p, dict) and isinstance(t, dict)
    chance = "n/a" if q["chance"] is None else f"{100 * q['chance']:.1f} %"
    print(f"{summary['label']}: queries {q['correct']}/{q['total']} ({100 * q['accuracy']:.1f} %, Wilson 95 % "
          f"{100 * q['wilson95'][0]:.1f}-{100 * q['wilson95'][1]:.1f} %; chance {chance}), parsing {p['correct']}/{p['total']}, "
          f"tasks {t['succeeded']}/{t['total']}")
    print("  by kind: " + ", ".join(
        f"{kind} {v['correct']}/{v['total']}" + ("" if v["chance"] is None else f" (chance {100 * v['chance']:.0f} %)")
        for kind, v in q["by_kind"].items()
    ))
    print("  " + truth_line(summary).replace("**", ""))


def _cmd_bench(args: argparse.Namespace) -> int:
    from signscene.bench.config import BenchConfig
    from signscene.bench.methods import parse_oracle
    from signscene.bench.run import run_benchmark
    from signscene.build import BuildConfig, resolve_structures
    from signscene.fuse.keyframes import KeyframeConfig
    from signscene.reason.factory import ReasonerConfig

    oracle = parse_oracle(args.oracle)
    structures = "annotations" if "structures" in oracle else resolve_structures(args.structures)
    chosen = {"signs": args.signs, "structures": structures, "paths": args.paths, "depth": args.depth, "masks": args.masks}
    config = BenchConfig(
        method=args.method, oracle=oracle, parser=args.parser, prompts=args.prompts, seed=args.seed,
        min_confidence=args.min_confidence,
        build=BuildConfig(signs=args.signs, paths=args.paths, structures=args.structures, depth=args.depth, masks=args.masks,
                          stride=args.stride, keyframes=KeyframeConfig(enabled=args.keyframes),
                          backend_options=backend_options_from(args, chosen)),
        reasoner=ReasonerConfig(name=args.reasoner, vlm=args.vlm, vlm_options=vlm_options_from(args), threshold=args.threshold),
    )
    with progress_bar(None, f"bench {args.method}", args.quiet, unit="scenario", leave=True) as bar:
        def progress(done: int, total: int) -> None:
            bar.total = total
            bar.update(1)

        summary = run_benchmark(args.dataset, args.out, config, jobs=args.jobs, executor=executor_from(args),
                                resume=args.resume, include_1b=args.include_1b, on_scenario=progress)
    _print_summary(summary)
    print(f"report: {args.out}/report.md   summary: {args.out}/summary.json")
    return 0


def _cmd_compare(args: argparse.Namespace) -> int:
    from signscene.bench.report import compare_runs

    result = compare_runs(args.runs)
    if args.json:
        print(json.dumps(result, indent=2))
        return 0
    width = max(12, *(len(r["label"]) for r in result["runs"]))
    print(f"{'method':<{width}} {'row':<10} {'queries':>10} {'acc %':>6} {'chance %':>8} {'wilson95 %':>13} "
          f"{'parsing':>9} {'tasks':>6}   paired vs first")
    for r in result["runs"]:
        q, d = r["queries"], r["paired_vs_first"]
        chance = "n/a" if r["chance"] is None else f"{100 * r['chance']:.1f}"
        print(f"{r['label']:<{width}} {r['row']:<10} {q['correct']:>4}/{q['total']:<5} {100 * q['accuracy']:6.1f} {chance:>8} "
              f"{100 * q['wilson95'][0]:5.1f}-{100 * q['wilson95'][1]:5.1f}  {r['parsing']['correct']:>4}/{r['parsing']['total']:<4} "
              f"{r['tasks']['succeeded']:>2}/{r['tasks']['total']:<3}  {d['difference']:+.3f} "
              f"(+{d['only_this_correct']}/-{d['only_first_correct']}, McNemar p={d['mcnemar_p']:.3g})")
    if any(r["row"] == "oracle" for r in result["runs"]):
        print("oracle rows: the stages named in +oracle(...) used simulator truth (annotations/); the others are perception only")
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    import time

    from signscene.bench.config import BenchConfig
    from signscene.bench.run import run_benchmark
    from signscene.sim.dataset import DatasetConfig, simulate_dataset
    from signscene.sim.record import RecordConfig

    out = Path(args.out)
    data = out / "data"
    t0 = time.perf_counter()
    config = DatasetConfig(seed=args.seed, env_types=("hospital_a", "mall_b"), scenarios_per_env=3, tasks_per_env=1,
                           record=RecordConfig(frames=24, query_walk_frames=4))
    print(f"1/2 simulating 6 scenarios (hospital, mall) with a task each into {data}", file=sys.stderr)
    with progress_bar(6, "simulate", args.quiet, unit="scenario", leave=True) as bar:
        simulate_dataset(data, config, jobs=args.jobs, on_scenario=lambda n: bar.update(1))
    print("2/2 offline pipeline, perception only: OCR sign boards, offline parser with temporal merge, seeded paths, "
          "geometric structures from depth, fusion, sign-centric maps, geometric reasoner", file=sys.stderr)
    with progress_bar(6, "bench", args.quiet, unit="scenario", leave=True) as bar:
        summary = run_benchmark(data, out, BenchConfig(), jobs=args.jobs, on_scenario=lambda d, t: bar.update(1))
    q, p, t = summary["queries"], summary["parsing"], summary["tasks"]
    chance = "n/a" if q["chance"] is None else f"{100 * q['chance']:.0f} %"
    print(f"SignScene demo finished in {time.perf_counter() - t0:.0f} s (perception only: no simulator truth read)")
    print(f"  grounding: {q['correct']}/{q['total']} queries answered correctly ({100 * q['accuracy']:.0f} %; chance {chance})")
    print(f"  parsing:   {p['correct']}/{p['total']} signs read right for the location of interest")
    print(f"  tasks:     {t['succeeded']}/{t['total']} multi-scenario tasks reached their destination")
    print(f"  look at:   {out / 'report.md'} (tables, failures), {out / 'maps'}/ (sign-centric maps), "
          f"{data}/E1/S1/images/ (frames)")
    print(f"  next:      signscene ground {out / 'scenes' / 'E1_S1.signscene'} --goal \"<a place on the sign>\" --render map.png")
    return 0


def _add_sim_arguments(sim: argparse.ArgumentParser) -> None:
    sim.add_argument("--out", required=True, help="dataset root to write")
    sim.add_argument("--seed", type=int, default=0, help="master seed (default: 0)")
    sim.add_argument("--envs", type=int, default=9, help="number of environment types, in table 1 order (default: 9)")
    sim.add_argument("--env", action="append", help="an explicit environment type (repeatable), e.g. --env mall_a")
    sim.add_argument("--scenarios-per-env", type=int, default=4, help="default: 4")
    sim.add_argument("--tasks-per-env", type=int, default=1, help="task graphs per environment, 3 scenarios each (default: 1)")
    sim.add_argument("--size", default="640x480", help="RGB size WxH (default: 640x480)")
    sim.add_argument("--frames", type=int, default=60, help="frames per scenario (default: 60)")
    sim.add_argument("--depth", choices=["lidar", "dense"], default="lidar", help="iPhone-like 256x192 LiDAR (default) or dense")
    sim.add_argument("--jobs", type=int, default=max(1, min(2, os.cpu_count() or 1)), help="parallel workers (default: 2)")
    add_executor_arguments(sim)
    sim.add_argument(
        "--difficulty", choices=["easy", "realistic", "hard"], default="realistic",
        help="preset: easy (the first simulator's worlds, byte for byte), realistic (closer branches, schematic "
             "arrows, distractor boards, pillars, people, motion blur, exposure changes, glare; the default) or hard "
             "(more of each); `signscene info DATASET --json` measures it")
    sim.set_defaults(func=_cmd_sim)


def _add_bench_arguments(bench: argparse.ArgumentParser) -> None:
    from signscene.bench.config import BenchConfig
    from signscene.fuse.keyframes import KeyframeConfig
    from signscene.pipeline.config import BuildConfig
    from signscene.reason.factory import REASONERS, ReasonerConfig

    bench.add_argument("dataset", help="dataset root (SiGNgapore layout)")
    bench.add_argument("--out", required=True, help="output folder")
    add_config_option(bench, BenchConfig, "method", choices=list(METHOD_LABELS),
                      more_help="; ".join(f"{name}: {text}" for name, text in METHOD_LABELS.items()))
    add_config_option(bench, BenchConfig, "seed")
    for name in ("signs", "paths"):
        add_config_option(bench, BuildConfig, name)
    add_config_option(bench, BuildConfig, "structures", more_help="'annotations' is the same as --oracle structures")
    bench.add_argument(
        "--oracle", default="", metavar="STAGES",
        help="comma-separated stages among signs,paths,structures that use simulator truth (annotations/) instead of "
             "perception, e.g. --oracle structures; the summary, report and compare label the run as an oracle row "
             "(default: none, perception only)",
    )
    for name in ("depth", "masks"):
        add_config_option(bench, BuildConfig, name)
    bench.add_argument("--models-dir", default=None, help="local model folders for the [models] backends (default: $SIGNSCENE_MODELS)")
    bench.add_argument("--backend-option", action="append", metavar="ROLE.OPTION=VALUE", help="extra backend option, repeatable")
    add_config_option(bench, BenchConfig, "parser")
    add_prompts_argument(bench)
    add_config_option(bench, ReasonerConfig, "name", "--reasoner", choices=list(REASONERS))
    add_config_option(bench, ReasonerConfig, "threshold")
    add_config_option(bench, BuildConfig, "stride")
    add_config_option(bench, KeyframeConfig, "enabled", "--no-keyframes")
    bench.add_argument("--jobs", type=int, default=1, help="parallel workers; results do not depend on it")
    add_executor_arguments(bench)
    bench.add_argument("--resume", action="store_true", help="skip scenarios and tasks already in DIR")
    bench.add_argument(
        "--include-1b", action="store_true",
        help="also run the E1b environment and T1b tasks, which the authors' BenchmarkEngine skips (default: skipped)",
    )
    add_config_option(bench, BenchConfig, "min_confidence", choices=[0, 1, 2])
    add_vlm_arguments(bench)
    bench.set_defaults(func=_cmd_bench)


def _add_compare_arguments(cmp_: argparse.ArgumentParser) -> None:
    cmp_.add_argument("runs", nargs="+", help="benchmark output folders")
    cmp_.add_argument("--json", action="store_true")
    cmp_.set_defaults(func=_cmd_compare)


def _add_demo_arguments(demo: argparse.ArgumentParser) -> None:
    demo.add_argument("--out", default="demo-out", help="output folder (default: demo-out)")
    demo.add_argument("--seed", type=int, default=0, help="simulation seed (default: 0)")
    demo.add_argument("--jobs", type=int, default=max(1, min(2, os.cpu_count() or 1)), help="parallel processes (default: 2)")
    demo.set_defaults(func=_cmd_demo)


def add_parsers(sub: LazySubcommands) -> None:
    """Add the ``sim``, ``bench``, ``compare`` and ``demo`` commands (``bench``'s options from :class:`BenchConfig`)."""
    sub.add_parser(
        "sim",
        help="simulate a dataset in the SiGNgapore layout (worlds, signs, frames, queries, tasks)",
        description=(
            "Generate procedural sign-navigation worlds of the paper's nine environment types, record a hand-held "
            "RGB-D trajectory around each junction's sign, and write scenarios with queries, simulator ground truth "
            "(annotations/) and task graphs. Same seed, same bytes."
        ),
        epilog="Example: signscene sim --out data/sim --envs 9 --scenarios-per-env 4  (the benchmark size, ~5 min)",
        arguments=_add_sim_arguments,
    )

    sub.add_parser(
        "bench",
        help="run the paper's benchmark (grounding queries, parsing, tasks) on a dataset",
        description=(
            "For every scenario and destination: build the SignScene, match, render, reason and choose one of the "
            "query's options; also parse success (table 2) and the task graphs. Writes queries.jsonl and tasks.jsonl "
            "as it goes, summary.json and report.md at the end, with accuracy per instruction kind and the chance "
            "level. By default perception reads no simulator truth; --oracle swaps it in per stage, labelled."
        ),
        epilog=(
            "Example: signscene bench data/sim --out runs/signscene --jobs 2; signscene bench data/sim --out runs/oracle "
            "--oracle structures; signscene bench data/sim --out runs/random --method random; then signscene compare runs/*"
        ),
        arguments=_add_bench_arguments,
    )

    sub.add_parser(
        "compare", help="compare benchmark runs side by side with chance and the paired difference",
        description=(
            "Print methods side by side, each with its chance level and its row kind: perception (no simulator truth), "
            "oracle (the stages in +oracle(...) used simulator truth) or chance (--method random); differences are "
            "paired per query against the first run (McNemar)."
        ),
        arguments=_add_compare_arguments,
    )

    sub.add_parser(
        "demo",
        help="simulate a small dataset and run the whole offline pipeline on it (about 2 minutes)",
        description=(
            "Simulate six scenarios (a hospital and a mall, each with a three-scenario task), then run the offline "
            "pipeline and the benchmark on them: no weights, no API key, no simulator truth (structures come from the "
            "offline geometric detector). Writes summary.json, report.md, the maps and the built scenes to --out."
        ),
        arguments=_add_demo_arguments,
    )
