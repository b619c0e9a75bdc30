"""Commands of the simulated robot: ``navigate`` (one episode) and ``navigate-bench`` (many)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from signscene.cli.common import _vlm_options, add_vlm_arguments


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


def add_parsers(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``navigate`` and ``navigate-bench`` commands."""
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
