"""Simulated benchmark datasets in the SiGNgapore layout: scenarios, queries and task graphs.

``<root>/E<k>/S<n>/`` scenarios (numbered across the whole dataset, as in the paper's
S1..S36), one environment type per ``E<k>`` folder, and ``<root>/E<k>/T<t>/`` tasks. A task
chains scenarios of one environment: the task's destination is written on each chained
scenario's sign (on a branch that has a query option), choosing that option leads to the next
scenario and any other option to the dead end (node 666); at the last scenario the destination
is the sign's "you are here" line, where the right answer is ``"done"``.

``<root>/sim.json`` records the configuration (with its ``difficulty`` preset, see
:mod:`signscene.sim.difficulty`), the seed of every world and the package version. Same arguments, same bytes, whatever ``jobs`` and
the executor are. A scenario whose recording raised twice is listed under ``failures`` there,
with the tasks that needed it, and the rest of the dataset is written.
"""

from __future__ import annotations

import dataclasses
import json
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import networkx as nx
import numpy as np

from signscene import __version__
from signscene.errors import ConfigError
from signscene.instructions import Instruction
from signscene.io.tasks import DEAD_END, TaskGraph, write_task
from signscene.parallel import Executor, ExecutorSpec, TaskFailure, ordered_map
from signscene.sim.difficulty import Difficulty, preset
from signscene.sim.envs import EnvType, env_spec
from signscene.sim.generate import generate_world
from signscene.sim.queries import QUERY_VIEW_HEIGHT_M, extra_places, option_points, query_view, visible_options
from signscene.sim.record import RecordConfig, default_intrinsics, record_scenario
from signscene.sim.render import Renderer
from signscene.sim.world import BranchKind, SignRow, World

__all__ = ["DatasetConfig", "ScenarioPlan", "plan_dataset", "simulate_dataset", "ENV_ORDER"]

ENV_ORDER = (
    EnvType.CAMPUS, EnvType.HOSPITAL_A, EnvType.HOSPITAL_B, EnvType.MALL_A, EnvType.MALL_B,
    EnvType.MALL_C, EnvType.MRT, EnvType.AIRPORT, EnvType.OUTDOORS,
)
"""The paper's table 1 order of environment types: E1 is campus ... E9 outdoors."""

CHAIN_LENGTH = 3


@dataclass(frozen=True, slots=True, kw_only=True)
class DatasetConfig:
    """What to simulate.

    Attributes:
        seed: master seed.
        envs: number of environment types (the first ``envs`` of :data:`ENV_ORDER`), or
            explicit names in ``env_types``.
        scenarios_per_env: scenarios in each environment.
        tasks_per_env: task graphs per environment (each chains 3 scenarios).
        record: how each scenario is recorded (size, frames, depth).
        env_types: explicit environment types (overrides ``envs``).
        difficulty: preset of worlds and recordings: ``easy`` (the first simulator's, byte for
            byte), ``realistic`` or ``hard``.
    """

    seed: int = 0
    envs: int = 9
    scenarios_per_env: int = 4
    tasks_per_env: int = 1
    record: RecordConfig = field(default_factory=RecordConfig)
    env_types: tuple[str, ...] = ()
    difficulty: str = Difficulty.EASY.value

    def __post_init__(self) -> None:
        preset(self.difficulty)

    def types(self) -> tuple[EnvType, ...]:
        if self.env_types:
            return tuple(EnvType(e) for e in self.env_types)
        if not 1 <= self.envs <= len(ENV_ORDER):
            raise ConfigError(f"envs must be 1..{len(ENV_ORDER)}, got {self.envs}")
        return ENV_ORDER[: self.envs]


@dataclass(frozen=True, slots=True, kw_only=True)
class ScenarioPlan:
    """One scenario to record: where, which world, which renames for tasks."""

    env_index: int
    env: EnvType
    number: int
    world_seed: int
    renames: tuple[tuple[str, str], ...] = ()


def _seed(*parts: int) -> int:
    return int(np.random.SeedSequence([int(p) for p in parts]).generate_state(1)[0] & 0x7FFFFFFF)


def _rename(world: World, renames: tuple[tuple[str, str], ...]) -> World:
    if not renames:
        return world
    table = dict(renames)
    signs = tuple(
        dataclasses.replace(s, rows=tuple(dataclasses.replace(r, location=table.get(r.location, r.location)) for r in s.rows))
        for s in world.signs
    )
    branches = tuple(
        dataclasses.replace(b, destinations=tuple(table.get(d, d) for d in b.destinations)) for b in world.branches
    )
    return dataclasses.replace(world, signs=signs, branches=branches)


def _visible_rows(world: World, record: RecordConfig, difficulty: str) -> list[SignRow]:
    """Rows of the first sign whose branch has a query option (path branches first)."""
    k = default_intrinsics(record.width, record.height, record.hfov_deg)
    renderer = Renderer(world)
    points = option_points(world, depth_m=record.option_depth_m)
    places = extra_places(world, points) if preset(difficulty).four_options else None
    # The recording's own query view (record_scenario searches it the same way).
    pose = query_view(world, renderer, k, points, QUERY_VIEW_HEIGHT_M, places=places, max_options=record.max_options)
    visible = visible_options(renderer.render(k, pose).depth, pose, k, points)
    rows = [r for r in world.signs[0].rows if r.branch_id is not None and r.branch_id in visible]
    # Path branches first, then long names (a task's destination replaces the name in place,
    # so it must not be longer than the text it replaces).
    return sorted(rows, key=lambda r: (world.branches[r.branch_id].kind is not BranchKind.PATH, -len(r.location), r.location))  # type: ignore[index]


def _all_names(world: World) -> set[str]:
    return {r.location for s in world.signs for r in s.rows} | {d for b in world.branches for d in b.destinations}


def plan_dataset(config: DatasetConfig) -> tuple[list[ScenarioPlan], list[TaskGraph], dict[int, str]]:
    """Decide every scenario's world and the task chains (cheap: no frames are rendered).

    Returns:
        scenario plans, task graphs (with placeholder letters filled in after recording),
        and the environment folder name of each environment index.
    """
    plans: list[ScenarioPlan] = []
    tasks: list[TaskGraph] = []
    env_names = {}
    number = 0
    for e, env in enumerate(config.types(), start=1):
        env_names[e] = f"E{e}"
        numbers = list(range(number + 1, number + config.scenarios_per_env + 1))
        number += config.scenarios_per_env
        seeds = {n: _seed(config.seed, e, n) for n in numbers}
        renames: dict[int, list[tuple[str, str]]] = {n: [] for n in numbers}
        chains = [numbers[i : i + CHAIN_LENGTH] for i in range(0, len(numbers), CHAIN_LENGTH)]
        chains = [c for c in chains if len(c) == CHAIN_LENGTH][: config.tasks_per_env]
        if config.tasks_per_env > len(chains):
            raise ConfigError(
                f"{config.tasks_per_env} task(s) per environment need {CHAIN_LENGTH * config.tasks_per_env} "
                f"scenarios per environment, got {config.scenarios_per_env}"
            )
        vocab = env_spec(env).vocabulary
        for t, chain in enumerate(chains, start=1):
            worlds = {n: generate_world(env, seeds[n], difficulty=config.difficulty) for n in chain}
            # The end scenario must have a "you are here" line to carry the destination.
            attempt = 0
            while not any(r.instruction is Instruction.LOCATIONAL for r in worlds[chain[-1]].signs[0].rows):
                attempt += 1
                seeds[chain[-1]] = _seed(config.seed, e, chain[-1], attempt)
                worlds[chain[-1]] = generate_world(env, seeds[chain[-1]], difficulty=config.difficulty)
            used = set().union(*(_all_names(w) for w in worlds.values()))
            steps = []
            for n in chain[:-1]:
                rows = _visible_rows(worlds[n], config.record, config.difficulty)
                if not rows:
                    raise ConfigError(f"scenario S{n} has no sign row with a visible option; try another seed")
                steps.append(rows[0])
            end_row = next(r for r in worlds[chain[-1]].signs[0].rows if r.instruction is Instruction.LOCATIONAL)
            limit = min(len(r.location) for r in steps)
            names = vocab.destinations + vocab.far
            candidates = sorted(d for d in names if d not in used and len(d) <= limit)
            if not candidates:  # fall back to the shortest unused names
                unused = sorted((d for d in names if d not in used), key=lambda d: (len(d), d))
                candidates = unused[:3]
            if not candidates:
                raise ConfigError(f"no unused destination name for a task in {env.value}")
            rng = np.random.default_rng([config.seed, e, t])
            dest = candidates[int(rng.integers(len(candidates)))]
            for n, row in zip(chain[:-1], steps, strict=True):
                renames[n].append((row.location, dest))
            renames[chain[-1]].append((end_row.location, dest))
            g = nx.MultiDiGraph()
            for n in chain[:-1]:
                g.add_node(n)
            g.add_node(chain[-1], type="terminal")
            g.add_node(DEAD_END)
            tasks.append(TaskGraph(task_id=len(tasks) + 1, destination=dest, start_id=chain[0], end_id=chain[-1],
                                   graph=g, ground_truth={"env": env_names[e], "chain": chain}))
        for n in numbers:
            plans.append(ScenarioPlan(env_index=e, env=env, number=n, world_seed=seeds[n], renames=tuple(renames[n])))
    return plans, tasks, env_names


def _record_one(args: tuple[ScenarioPlan, str, RecordConfig, int, str]) -> tuple[int, dict[str, int], dict[str, str]]:
    plan, root, record, seed, difficulty = args
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    world = _rename(generate_world(plan.env, plan.world_seed, difficulty=difficulty), plan.renames)
    out = Path(root) / f"E{plan.env_index}" / f"S{plan.number}"
    result = record_scenario(world, out, seed=_seed(seed, plan.number, 99), config=record, difficulty=difficulty)
    letters = {q.destination: q.answer for q in result.queries}
    return plan.number, result.option_branches, letters


def simulate_dataset(
    root: str | Path,
    config: DatasetConfig | None = None,
    *,
    jobs: int = 1,
    executor: str | ExecutorSpec | Executor = "local",
    on_scenario: Callable[[int], None] | None = None,
) -> dict[str, object]:
    """Simulate a whole dataset into ``root`` and return the contents of ``sim.json``.

    Scenarios are recorded as ``jobs`` tasks at a time on ``executor`` (see
    :func:`signscene.parallel.ordered_map`). A scenario whose task raised twice, and every task
    graph through it, is left out and listed in ``failures`` (a key only present then); so is a
    task graph whose destination is no option of the recorded query of a scenario on its chain.
    """
    config = config or DatasetConfig()
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    plans, tasks, env_names = plan_dataset(config)
    work = [(p, str(root), config.record, config.seed, config.difficulty) for p in plans]
    letters: dict[int, dict[str, str]] = {}
    failures: list[dict[str, object]] = []
    done = 0
    for result in ordered_map(_record_one, work, jobs, executor=executor):
        if isinstance(result, TaskFailure):
            plan = plans[result.index]
            failures.append({"scenario": f"S{plan.number}", "env": env_names[plan.env_index], "error": result.message})
        else:
            number, _, found = result
            letters[number] = found
        done += 1
        if on_scenario:
            on_scenario(done)
    for task in tasks:
        chain = task.ground_truth["chain"]  # type: ignore[index]
        env = task.ground_truth["env"]  # type: ignore[index]
        lost = [n for n in chain if n not in letters]  # type: ignore[attr-defined]
        if lost:
            failures.append({"task": f"T{task.task_id}", "env": env,
                             "error": "not written: its scenario(s) " + ", ".join(f"S{n}" for n in lost) + " failed"})
            continue
        # The planner chose the destination among the branches the query view showed; the
        # recorded query frame can lose it (a person walking in front of its option point):
        # the task is then not written, and says why, instead of failing the whole dataset.
        missing = [a for a in chain[:-1] if letters[a].get(task.destination) is None]
        if missing:
            failures.append({"task": f"T{task.task_id}", "env": env,
                             "error": f"not written: its destination {task.destination!r} is no option of the query in "
                                      + ", ".join(f"S{n}" for n in missing)})
            continue
        answers = []
        for a, b in zip(chain[:-1], chain[1:], strict=True):
            letter = letters[a][task.destination]
            answers.append(letter)
            task.graph.add_edge(a, b, action=letter)
            for wrong in _query_letters(root / env / f"S{a}"):
                if wrong != letter:
                    task.graph.add_edge(a, DEAD_END, action=wrong)
        answers.append("done")
        write_task(root / env / f"T{task.task_id}", dataclasses.replace(task, ground_truth=answers))
    meta: dict[str, object] = {
        "generator": "signscene-sim",
        "version": __version__,
        "config": {
            "seed": config.seed,
            "difficulty": config.difficulty,
            "environments": [e.value for e in config.types()],
            "scenarios_per_env": config.scenarios_per_env,
            "tasks_per_env": config.tasks_per_env,
            "record": dataclasses.asdict(config.record),
        },
        "environments": {env_names[p.env_index]: p.env.value for p in plans},
        "scenarios": {f"S{p.number}": {"env": env_names[p.env_index], "world_seed": p.world_seed} for p in plans},
    }
    if failures:
        meta["failures"] = failures
    (root / "sim.json").write_text(json.dumps(meta, indent=2) + "\n", encoding="utf-8")
    return meta


def _query_letters(scenario: Path) -> list[str]:
    path = scenario / "VQA" / "query.json"
    if not path.exists():
        return []
    data = json.loads(path.read_text(encoding="utf-8"))
    return [next(iter(a)) for a in data["answers"]]
