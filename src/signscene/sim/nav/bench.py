"""The sign-following navigation benchmark (``signscene navigate-bench``).

Episode ``i`` of a benchmark with seed ``s`` runs in environment ``ENVS[i % 9]`` (or the one
given), on a world seeded from ``(s, i)``, with the destination 2 to 4 signs away
(:func:`~signscene.sim.nav.episode.episode_hops`). Records are appended to
``episodes.jsonl`` as each episode finishes; ``summary.json`` aggregates them and names what
the robot perceived with and what the simulator supplied (``perception``, ``oracle``,
``arrival``, see :func:`~signscene.sim.nav.episode.resolved_perception`). An episode whose
task raised twice (see :mod:`signscene.parallel`) is recorded as failed with reason ``"error"``.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from signscene.parallel import Executor, ExecutorSpec, TaskFailure, ordered_map
from signscene.sim.dataset import ENV_ORDER
from signscene.sim.nav.episode import (
    EpisodeConfig,
    episode_hops,
    resolved_perception,
    run_episode,
)

__all__ = ["episode_config", "run_navigate_bench", "summarize"]


def _seed(*parts: int) -> int:
    return int(np.random.SeedSequence([int(p) for p in parts]).generate_state(1)[0] & 0x7FFFFFFF)


def episode_config(base: EpisodeConfig, seed: int, episode: int, env: str | None = None) -> EpisodeConfig:
    """The configuration of bench episode ``episode`` (see the module docstring)."""
    chosen = env if env is not None else ENV_ORDER[episode % len(ENV_ORDER)].value
    return replace(base, env=chosen, seed=_seed(seed, episode), hops=episode_hops(seed, episode), goal=None)


def summarize(records: list[dict[str, Any]]) -> dict[str, Any]:
    """``summary.json``: success rate, path ratio over successful episodes, signs read, VLM calls, timings.

    Timings: ``perception_ms`` (mean per perceived frame, averaged over episodes) and
    ``perception_ms_p90_worst`` (the worst episode's 90th percentile); ``decision_ms`` (a
    sign read or a grounding, during which the robot stands); ``realtime_factor``, the
    robot's own computing (perception, fusion, planning, decisions; not the simulator, not
    VLM calls) per second of robot time: below 1 the loop keeps up on the core it ran on;
    ``perceived_hz``, frames perceived per second of robot time.
    """
    ok = [r for r in records if r["succeeded"]]
    ratios = [r["path_ratio"] for r in ok if r.get("path_ratio") is not None]
    dms = [r["decision_ms"] for r in records if r.get("decision_ms") is not None]
    pms = [r["perception_ms"] for r in records if r.get("perception_ms") is not None]
    ticks = [r["control_tick_ms"] for r in records if r.get("control_tick_ms") is not None]
    loop_s = sum(r.get("loop_s", 0.0) for r in records)
    robot_s = sum(r["time_s"] for r in records)
    frames = sum(r.get("perception_frames", 0) for r in records)
    failures: dict[str, int] = {}
    for r in records:
        if not r["succeeded"]:
            failures[r["reason"]] = failures.get(r["reason"], 0) + 1
    n = len(records)
    return {
        "episodes": n,
        "succeeded": len(ok),
        "success_rate": round(len(ok) / n, 4) if n else None,
        "mean_path_ratio": round(float(np.mean(ratios)), 4) if ratios else None,
        "signs_read": int(sum(r["signs_read"] for r in records)),
        "backtracks": int(sum(r.get("backtracks", 0) for r in records)),
        "vlm_calls": int(sum(r["vlm_calls"] for r in records)),
        "decision_ms": round(float(np.mean(dms)), 3) if dms else None,
        "perception_ms": round(float(np.mean(pms)), 3) if pms else None,
        "perception_ms_p90_worst": max((r["perception_ms_p90"] for r in records if r.get("perception_ms_p90") is not None), default=None),
        "control_tick_ms": round(float(np.mean(ticks)), 4) if ticks else None,
        "realtime_factor": round(loop_s / robot_s, 4) if robot_s > 0 else None,
        "perceived_hz": round(frames / robot_s, 3) if robot_s > 0 else None,
        "failures": dict(sorted(failures.items())),
    }


def _run_one(item: tuple[EpisodeConfig, int, Path]) -> dict[str, Any]:
    cfg, i, out = item
    rec = run_episode(cfg, out_dir=out / "episodes", name=f"ep{i:03d}")
    rec["episode"] = i
    return rec


def _failed_episode(cfg: EpisodeConfig, i: int, failure: TaskFailure) -> dict[str, Any]:
    """The record of an episode whose task raised on every attempt: not reached, reason ``error``."""
    return {"episode": i, "env": cfg.env, "seed": cfg.seed, "hops": cfg.hops, "succeeded": False, "reason": "error",
            "error": failure.message, "signs_read": 0, "backtracks": 0, "vlm_calls": 0, "time_s": 0.0}


def run_navigate_bench(episodes: int, seed: int, out_dir: str | Path, *, base: EpisodeConfig | None = None,
                       env: str | None = None, jobs: int = 1, executor: str | ExecutorSpec | Executor = "local",
                       on_episode: Callable[[dict[str, Any]], None] | None = None) -> dict[str, Any]:
    """Run ``episodes`` episodes; writes ``episodes.jsonl``, ``summary.json``, plots and maps under ``out_dir``.

    ``jobs`` workers of ``executor`` (``local`` processes, ``ray``, ``ray:auto``, ``ray:HOST:PORT``)
    run episodes side by side; the records (in episode order) depend on neither, apart from the timings.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    base = base or EpisodeConfig()
    path = out / "episodes.jsonl"
    path.unlink(missing_ok=True)
    work = [(episode_config(base, seed, i, env), i, out) for i in range(episodes)]
    records = []
    with path.open("a", encoding="utf-8") as sink:
        def take(rec: dict[str, Any]) -> None:
            sink.write(json.dumps(rec, sort_keys=True) + "\n")
            sink.flush()
            records.append(rec)
            if on_episode is not None:
                on_episode(rec)

        for rec in ordered_map(_run_one, work, jobs, executor=executor):
            take(_failed_episode(*work[rec.index][:2], rec) if isinstance(rec, TaskFailure) else rec)
    used = resolved_perception(base)
    summary = {"seed": seed, "pipeline": "vlm" if base.vlm else "offline", "signs_detector": used["perception"]["signs"],
               **used, **summarize(records)}
    (out / "summary.json").write_text(json.dumps(summary, indent=2, sort_keys=True) + "\n", encoding="utf-8")
    return summary
