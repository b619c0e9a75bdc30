"""Commands of the simulated robot: ``navigate`` (one episode) and ``navigate-bench`` (many)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from signscene.cli.common import (
    add_executor_arguments,
    add_vlm_arguments,
    executor_from,
    progress_bar,
    vlm_options_from,
)
from signscene.cli.lazy import LazySubcommands
from signscene.cli.options import add_config_option
from signscene.cli.view import add_rerun_argument

_ORACLE_HELP = ("stages to take from the simulator instead of perceiving or deciding them, any of signs, paths, "
                "structures, arrival (comma separated; default: none, perception only). arrival: the episode ends "
                "when the simulator says the robot is in the destination region, instead of the robot stopping "
                "where it reads a 'you are here' line naming its goal. Outputs name every resolved backend")


def _episode_base(args: argparse.Namespace):  # type: ignore[no-untyped-def]
    from signscene.sim.nav.config import EpisodeConfig, parse_oracle

    return EpisodeConfig(signs=args.signs, paths=args.paths, structures=args.structures, oracle=parse_oracle(args.oracle),
                         vlm=args.vlm, vlm_options=vlm_options_from(args) if args.vlm else None)


def _add_perception_arguments(p: argparse.ArgumentParser) -> None:
    """``--signs``, ``--paths`` and ``--structures`` from :class:`~signscene.sim.nav.config.EpisodeConfig`, and ``--oracle``."""
    from signscene.sim.nav.config import EpisodeConfig

    for name in ("signs", "paths", "structures"):
        add_config_option(p, EpisodeConfig, name)
    p.add_argument("--oracle", default="", metavar="STAGES", help=_ORACLE_HELP)


def _cmd_navigate(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from signscene.sim.nav.episode import run_episode

    cfg = replace(_episode_base(args), env=args.env, seed=args.seed, hops=args.hops, goal=args.goal)
    out = Path(args.out)
    if args.rerun:
        from signscene.cli.view import open_viz

        with open_viz(args.rerun) as viz:
            rec = run_episode(cfg, out_dir=out, record_dir=args.record, name="episode", viz=viz)
    else:
        rec = run_episode(cfg, out_dir=out, record_dir=args.record, name="episode")
    if args.json:
        print(json.dumps({k: v for k, v in rec.items() if k != "record"}, indent=2, sort_keys=True))
        return 0 if rec["succeeded"] else 1
    verdict = "reached" if rec["succeeded"] else "did not reach"
    print(f"{rec['env']} seed {rec['seed']}: {verdict} {rec['goal']!r} ({rec['reason']})")
    used = ", ".join(f"{k} {v}" for k, v in rec["perception"].items())
    print(f"  perception: {used}; arrival by {rec['arrival']}"
          + (f"; oracle: {', '.join(rec['oracle'])}" if rec["oracle"] else " (perception only)"))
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
    from signscene.sim.nav.bench import run_navigate_bench

    with progress_bar(args.episodes, "navigate", args.quiet, unit="episode", leave=True) as bar:
        summary = run_navigate_bench(args.episodes, args.seed, args.out, base=_episode_base(args), env=args.env,
                                     jobs=args.jobs, executor=executor_from(args), on_episode=lambda rec: bar.update(1))
    print(json.dumps(summary, indent=2, sort_keys=True))
    return 0


def _add_navigate_arguments(nav: argparse.ArgumentParser) -> None:
    from signscene.sim.nav.config import EpisodeConfig

    for name in ("goal", "seed", "env", "hops"):
        add_config_option(nav, EpisodeConfig, name)
    nav.add_argument("--out", default="navigate-out", help="output folder (default: navigate-out)")
    nav.add_argument("--record", metavar="DIR", default=None,
                     help="also write each junction decision as a scenario DIR/E1/S<k>/ (SiGNgapore layout with a "
                     "query and simulator truth) that `signscene bench DIR --signs annotations --paths annotations` grades")
    _add_perception_arguments(nav)
    nav.add_argument("--json", action="store_true", help="print the episode record as JSON")
    add_rerun_argument(nav)
    add_vlm_arguments(nav)
    nav.set_defaults(func=_cmd_navigate)


def _add_navigate_bench_arguments(navb: argparse.ArgumentParser) -> None:
    navb.add_argument("--episodes", type=int, default=20, help="number of episodes (default: 20)")
    navb.add_argument("--seed", type=int, default=0, help="benchmark seed (default: 0)")
    navb.add_argument("--env", default=None, help="one environment type for every episode (default: all in turn)")
    navb.add_argument("--out", default="navigate-bench-out", help="output folder")
    _add_perception_arguments(navb)
    navb.add_argument("--jobs", type=int, default=1,
                      help="parallel workers (each episode's perception runs on one core); results do not depend on it")
    add_executor_arguments(navb)
    add_vlm_arguments(navb)
    navb.set_defaults(func=_cmd_navigate_bench)


def add_parsers(sub: LazySubcommands) -> None:
    """Add the ``navigate`` and ``navigate-bench`` commands (episode options from :class:`~signscene.sim.nav.config.EpisodeConfig`)."""
    sub.add_parser(
        "navigate", help="one sign-following episode of a simulated robot in a multi-junction world",
        description="Drive a simulated robot to --goal by reading signs (active SignScene at each junction) until it "
        "reads a 'you are here' line naming the goal and stops there; the simulator then judges the stop (within 2 m "
        "of the destination). Perception only unless --oracle names stages. Writes a "
        "top-down trajectory plot, the sign-centric map of each decision and the episode record to --out.",
        arguments=_add_navigate_arguments,
    )

    sub.add_parser(
        "navigate-bench", help="many sign-following episodes: success rate, path ratio, timings",
        description="Episodes in the nine environment types in turn, destinations 2-4 signs away; perception only "
        "unless --oracle names stages (e.g. --oracle signs,paths,structures,arrival for the old simulator-fed runs); writes "
        "episodes.jsonl (as it goes), summary.json (with the resolved perception and oracle) and per-episode plots and maps to --out.",
        arguments=_add_navigate_bench_arguments,
    )
