"""Benchmark summaries (``summary.json``), human reports (``report.md``), and comparisons.

Every summary names the resolved perception backends (``perception``), the stages that read
simulator truth (``oracle``: empty for perception only), accuracy per instruction kind of the
queried cue (``queries.by_kind``) and the chance level (``queries.chance``: the expected
accuracy of a uniform pick among each query's options), so no number stands without the
truth it used and the level it must beat.
"""

from __future__ import annotations

import json
from collections import Counter, defaultdict
from pathlib import Path
from typing import TYPE_CHECKING, Any

from signscene.bench.stats import mcnemar_exact, wilson_interval
from signscene.errors import DataError
from signscene.instructions import meaning

if TYPE_CHECKING:
    from signscene.bench.config import BenchConfig

__all__ = ["KINDS", "by_kind", "chance", "compare_runs", "load_run", "summarize_run", "truth_line", "write_report"]

KINDS = ("arrow", "compound", "structure")
"""Instruction kinds that ``queries.by_kind`` always reports (others only when present)."""


def _kind(instruction: str | None) -> str:
    if instruction is None:
        return "unknown"
    try:
        return str(meaning(instruction).kind)
    except DataError:
        return "unknown"


def chance(records: list[dict[str, Any]]) -> float | None:
    """Mean of ``1 / options`` over the records whose option count is known (None if none is).

    >>> chance([{"options": 2}, {"options": 4}])
    0.375
    """
    counts = [r["options"] for r in records if r.get("options") is not None]
    if not counts:
        return None
    return round(sum(1.0 / n for n in counts if n > 0) / len(counts), 4)


def by_kind(records: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """Correct/total and chance per kind of the queried cue's true instruction."""
    groups: dict[str, list[dict[str, Any]]] = {k: [] for k in KINDS}
    for r in records:
        groups.setdefault(_kind(r.get("truth_instruction")), []).append(r)
    return {
        kind: {"correct": sum(bool(r["correct"]) for r in rs), "total": len(rs), "chance": chance(rs)}
        for kind, rs in groups.items()
        if rs or kind in KINDS
    }


def _num(name: str) -> tuple[int, str]:
    digits = "".join(ch for ch in name if ch.isdigit())
    return (int(digits) if digits else 0, name)


def _prompts_used(config: BenchConfig) -> str:
    from signscene.signs.understand import prompt_set_used

    return prompt_set_used(config.parser, vlm_spec=config.reasoner.vlm, prompts=config.prompts)


def summarize_run(
    records: list[dict[str, Any]], tasks: list[dict[str, Any]], config: BenchConfig, *, dataset: str
) -> dict[str, Any]:
    """The ``summary.json`` of a run; ``config`` is the :class:`~signscene.bench.config.BenchConfig` as run
    (``summary["config"]`` is its :meth:`~signscene.bench.config.BenchConfig.to_json_dict`)."""
    from signscene.bench.methods import METHOD_LABELS

    correct = sum(bool(r["correct"]) for r in records)
    total = len(records)
    lo, hi = wilson_interval(correct, total)
    by_env: dict[str, dict[str, int]] = {}
    by_scenario: dict[str, dict[str, int]] = {}
    for r in records:
        for table, key in ((by_env, r["env"]), (by_scenario, f"{r['env']}/{r['scenario']}")):
            entry = table.setdefault(key, {"correct": 0, "total": 0})
            entry["total"] += 1
            entry["correct"] += int(bool(r["correct"]))
    parsed = [r for r in records if r.get("parse_correct") is not None]
    succeeded = [t for t in tasks if t["succeeded"]]
    return {
        "method": config.method,
        "label": config.label(),
        "description": METHOD_LABELS[config.method],
        "perception": config.perception(),
        "oracle": config.truth_stages(),
        "config": config.to_json_dict(),
        "prompts": _prompts_used(config),
        "dataset": dataset,
        "queries": {"correct": correct, "total": total, "accuracy": round(correct / total, 4) if total else 0.0,
                    "wilson95": [round(lo, 4), round(hi, 4)], "chance": chance(records), "by_kind": by_kind(records)},
        "by_env": dict(sorted(by_env.items(), key=lambda kv: _num(kv[0]))),
        "by_scenario": dict(sorted(by_scenario.items(), key=lambda kv: tuple(_num(p) for p in kv[0].split("/")))),
        "parsing": {"correct": sum(bool(r["parse_correct"]) for r in parsed), "total": len(parsed)},
        "failure_stages": dict(sorted(Counter(r.get("failure_stage") for r in records if not r["correct"]).items(), key=lambda kv: str(kv[0]))),
        "tasks": {"succeeded": len(succeeded), "total": len(tasks),
                  "mean_steps": round(sum(t["steps"] for t in succeeded) / len(succeeded), 3) if succeeded else None},
    }


def _pct(value: float | None) -> str:
    return "n/a" if value is None else f"{100 * value:.1f} %"


def _frac(entry: dict[str, Any]) -> str:
    return f"{entry['correct']}/{entry['total']}" + (f" ({100 * entry['correct'] / entry['total']:.1f} %)" if entry["total"] else "")


def truth_line(summary: dict[str, Any]) -> str:
    """One sentence: the perception backends and which stages used simulator truth."""
    perception = summary.get("perception") or {}
    used = ", ".join(f"{k}={v}" for k, v in perception.items())
    oracle = summary.get("oracle") or []
    if oracle:
        return f"Perception: {used}. **Oracle run: {', '.join(oracle)} from simulator truth (annotations/).**"
    return f"Perception: {used}. Perception only: no stage read simulator truth."


def write_report(out: Path, records: list[dict[str, Any]], tasks: list[dict[str, Any]], summary: dict[str, Any]) -> None:
    q = summary["queries"]
    lines = [
        f"# SignScene benchmark: `{summary['label']}`",
        "",
        f"Method: {summary['description']}.",
        "",
        truth_line(summary),
        "",
        f"Dataset `{summary['dataset']}`. Configuration: "
        + ", ".join(f"{k}={v}" for k, v in summary["config"].items() if v is not None) + ".",
        "",
        f"**Queries: {q['correct']}/{q['total']} ({100 * q['accuracy']:.1f} %), Wilson 95 % "
        f"[{100 * q['wilson95'][0]:.1f}, {100 * q['wilson95'][1]:.1f}] %; chance {_pct(q['chance'])}** "
        "(a uniform pick among each query's options).",
        "",
        "## Queries by the kind of the queried instruction (its truth)",
        "",
        "| kind | correct | chance |",
        "|---|---|---|",
    ]
    lines += [f"| {kind} | {_frac(v)} | {_pct(v['chance'])} |" for kind, v in q["by_kind"].items()]
    lines += [
        "",
        "## Grounding per scenario (paper table 1 layout)",
        "",
    ]
    per_env: dict[str, list[tuple[str, dict[str, int]]]] = defaultdict(list)
    for key, v in summary["by_scenario"].items():
        env, sc = key.split("/")
        per_env[env].append((sc, v))
    header = ["environment", *("scenarios k/n",), "environment k/n"]
    lines += ["| " + " | ".join(header) + " |", "|---|---|---|"]
    for env, items in per_env.items():
        cells = " ".join(f"{sc} {v['correct']}/{v['total']}" for sc, v in items)
        e = summary["by_env"][env]
        lines.append(f"| {env} | {cells} | {e['correct']}/{e['total']} |")
    lines.append(f"| **all** | | **{q['correct']}/{q['total']}** |")
    p = summary["parsing"]
    lines += [
        "",
        "## Parsing of the location of interest (paper table 2)",
        "",
        f"{p['correct']}/{p['total']} queries whose matched location carries the true instruction "
        f"(parser `{summary['config']['parser']}`, prompt set `{summary.get('prompts', 'signscene')}`, "
        f"{summary['config']['max_views']} view(s) merged).",
        "",
        "## Where the wrong answers come from",
        "",
        "| stage | queries |",
        "|---|---|",
    ]
    lines += [f"| {stage} | {n} |" for stage, n in summary["failure_stages"].items()]
    t = summary["tasks"]
    lines += ["", "## Tasks (the authors' interactive harness)", "",
              f"{t['succeeded']}/{t['total']} succeeded" + (f", mean {t['mean_steps']} steps." if t["mean_steps"] else "."), ""]
    if t.get("rules"):
        skipped = ", ".join(t.get("skipped") or []) or "none"
        lines += [f"Rules: {t['rules']}. Skipped as their benchmark does: {skipped}"
                  + (" (E1b/T1b included on request)." if t.get("include_1b") else "."), ""]
    if tasks:
        lines += ["| task | destination | result | steps | actions |", "|---|---|---|---|---|"]
        lines += [f"| {r['key']} | {r['destination']} | {'ok' if r['succeeded'] else r['reason']} | {r['steps']} | {' '.join(r['actions'])} |"
                  for r in tasks]
    failures = [r for r in records if not r["correct"]]
    lines += ["", "## Failures", ""]
    if not failures:
        lines.append("None.")
    for r in failures:
        link = f" [map]({r['map_png']})" if r.get("map_png") else ""
        why = r.get("reason") or (r["failures"][0]["message"] if r.get("failures") else "")
        lines.append(
            f"- {r['env']}/{r['scenario']} **{r['destination']}**: answered {r['answer']}, truth {r['truth']}; "
            f"stage {r.get('failure_stage')}; sign said {r.get('instruction')} (truth {r.get('truth_instruction')}); {why}{link}"
        )
    (out / "report.md").write_text("\n".join(lines) + "\n", encoding="utf-8")


def load_run(path: str | Path) -> tuple[dict[str, Any], dict[str, dict[str, Any]]]:
    out = Path(path)
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    records = {}
    for line in (out / "queries.jsonl").read_text(encoding="utf-8").splitlines():
        if line.strip():
            rec = json.loads(line)
            records[rec["key"]] = rec
    return summary, records


def _legacy_oracle(summary: dict[str, Any]) -> list[str]:
    """Stages that used truth in a summary written before ``oracle`` was recorded."""
    config = summary.get("config", {})
    # 'auto' structures meant simulator truth wherever annotations/ existed.
    return [stage for stage in ("signs", "paths", "structures")
            if config.get(stage) == "annotations" or (stage == "structures" and config.get(stage) == "auto")]


def compare_runs(paths: list[str | Path]) -> dict[str, Any]:
    """Methods side by side, with chance, the stages that used truth, and the paired difference against the first run."""
    runs = [load_run(p) for p in paths]
    base_summary, base = runs[0]
    rows = []
    for (summary, recs), path in zip(runs, paths, strict=True):
        common = sorted(set(base) & set(recs))
        only_base = sum(base[k]["correct"] and not recs[k]["correct"] for k in common)
        only_this = sum(recs[k]["correct"] and not base[k]["correct"] for k in common)
        oracle = summary["oracle"] if "oracle" in summary else _legacy_oracle(summary)
        label = summary.get("label") or summary["method"] + (f"+oracle({','.join(oracle)})" if oracle else "")
        queries = dict(summary["queries"])
        if "chance" not in queries:
            queries["chance"] = chance(list(recs.values()))
        rows.append({
            "run": str(path), "method": summary["method"], "label": label,
            "row": "oracle" if oracle else ("chance" if summary["method"] == "random" else "perception"),
            "oracle": oracle, "perception": summary.get("perception"), "queries": queries,
            "chance": queries["chance"], "parsing": summary["parsing"], "tasks": summary["tasks"],
            "paired_vs_first": {"common": len(common), "only_first_correct": only_base, "only_this_correct": only_this,
                                "difference": round((only_this - only_base) / len(common), 4) if common else 0.0,
                                "mcnemar_p": round(mcnemar_exact(only_base, only_this), 6)},
        })
    return {"first": str(paths[0]), "runs": rows}
