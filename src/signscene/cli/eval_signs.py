"""The ``eval-signs`` command: sign understanding on SiGNgapore2D, scored by the benchmark's rules."""

from __future__ import annotations

import argparse
import json
from collections.abc import Collection
from pathlib import Path
from typing import TYPE_CHECKING, Any

from signscene.cli.common import (
    add_executor_arguments,
    add_prompts_argument,
    add_vlm_arguments,
    executor_from,
    progress_bar,
    vlm_options_from,
)
from signscene.cli.lazy import LazySubcommands

if TYPE_CHECKING:
    from signscene.signs.base import SignParser
    from signscene.signs.signgapore2d import SignResult, TruthSign

_ParserSpec = tuple[str, "str | None", str, str]
"""(parser name, VLM spec, VLM options as JSON, prompt set): what a worker builds its parser from."""

_METRICS = (
    ("text_precision", "text precision"),
    ("text_recall", "text recall"),
    ("text_sign_accuracy", "text sign accuracy"),
    ("symbol_precision", "symbol precision"),
    ("symbol_recall", "symbol recall"),
    ("symbol_sign_accuracy", "symbol sign accuracy"),
)


def _pct(value: float | None) -> str:
    return "   n/a" if value is None else f"{100 * value:6.1f}"


def _parser(spec: _ParserSpec) -> SignParser:
    """The parser of ``spec``, built once per worker process (its models load for its first photo)."""
    from signscene.parallel import worker_cache
    from signscene.signs.understand import make_parser

    name, vlm, options, prompts = spec
    return worker_cache(("eval-signs", spec), lambda: make_parser(name, vlm_spec=vlm, vlm_options=json.loads(options),
                                                                  prompts=prompts))


def _read_photo(item: tuple[_ParserSpec, tuple[TruthSign, ...], str, int, float]) -> tuple[tuple[SignResult, ...], list[dict[str, Any]]]:
    """One task: the signs of one photo, read and scored (as :func:`evaluate_parser` does)."""
    from signscene.signs.signgapore2d import evaluate_parser

    spec, signs, images, votes, margin = item
    summary, records = evaluate_parser(signs, images, _parser(spec), votes=votes, margin=margin)
    return summary.signs, records


def _evaluate_by_photo(
    truth: Collection[TruthSign], exclusions: Collection[str], images: Path, spec: _ParserSpec, args: argparse.Namespace,
    source: dict[str, object],
) -> tuple[Any, list[dict[str, Any]]]:
    """``evaluate_parser`` with one task per photo on ``--executor``: the same summary and predictions, in order.

    A photo whose task raised twice has each of its signs scored empty, issue ``parse-failed``.
    """
    from signscene.parallel import TaskFailure, ordered_map
    from signscene.signs.signgapore2d import kept_signs
    from signscene.signs.signgapore2d.score import score_sign, summarize

    kept, unreadable, excluded = kept_signs(truth, exclusions)
    photos: dict[str, list[int]] = {}
    for position, sign in enumerate(kept):
        photos.setdefault(sign.image_path, []).append(position)
    groups = list(photos.values())
    work = [(spec, tuple(kept[p] for p in g), str(images), args.votes, args.margin) for g in groups]
    results: dict[int, SignResult] = {}
    predictions: dict[int, dict[str, Any]] = {}
    with progress_bar(len(kept), "eval-signs", args.quiet or args.json) as bar:
        for n, outcome in enumerate(ordered_map(_read_photo, work, args.jobs, executor=executor_from(args))):
            group = groups[n]
            if isinstance(outcome, TaskFailure):
                for p in group:
                    s = kept[p]
                    results[p] = score_sign(crop_name=s.crop_name, image_path=s.image_path, index=s.index, truth=s.truth(),
                                            predicted=None, issue="parse-failed", message=outcome.message)
            else:
                scored, records = outcome
                by_crop = {r["frame_path"]: r for r in records}
                for p, result in zip(group, scored, strict=True):
                    results[p] = result
                    if kept[p].crop_name in by_crop:
                        predictions[p] = by_crop[kept[p].crop_name]
            bar.update(len(group))
    summary = summarize([results[p] for p in range(len(kept))], unreadable=unreadable, excluded=excluded, source=source)
    return summary, [predictions[p] for p in sorted(predictions)]


def _cmd_eval_signs(args: argparse.Namespace) -> int:
    from signscene.errors import ConfigError
    from signscene.signs import signgapore2d as sg

    truth = sg.load_ground_truth(args.ground_truth)
    exclusions = sg.load_exclusions(args.exclude) if args.exclude else frozenset()
    source: dict[str, object] = {"ground_truth": str(args.ground_truth), "exclude": args.exclude}
    predictions = None
    if args.predictions is not None:
        if args.parser is not None:
            raise ConfigError("give either --predictions FILE (score a result file) or --parser NAME (read the crops), not both")
        source.update(predictions=str(args.predictions), prompts="n/a (predictions file)")
        summary = sg.evaluate_predictions(truth, sg.load_predictions(args.predictions), exclusions=exclusions, source=source)
    else:
        from signscene.signs.understand import prompt_set_used

        name = args.parser or "offline"
        if args.votes < 1:
            raise ConfigError(f"--votes must be at least 1, got {args.votes}")
        prompts = prompt_set_used(name, vlm_spec=args.vlm, prompts=args.prompts)
        if args.votes > 1 and (prompts == "none" or not args.no_cache):
            raise ConfigError(
                "--votes above 1 needs a VLM parser and --no-cache: an offline parser, or a cached reply, "
                "gives the same answer every time, so the votes would be copies"
            )
        images = Path(args.images) if args.images else Path(args.ground_truth).resolve().parent / "images"
        if not images.is_dir():
            raise ConfigError(f"images folder {images} not found; pass --images DIR (the dataset's images/)")
        spec: _ParserSpec = (name, args.vlm, json.dumps(vlm_options_from(args), sort_keys=True), args.prompts)
        source.update(parser=_parser(spec).name, prompts=prompts, votes=args.votes, margin=args.margin, images=str(images))
        summary, predictions = _evaluate_by_photo(truth, exclusions, images, spec, args, source)
    if args.out:
        sg.write_run(args.out, summary, predictions)
    data = summary.to_json_dict()
    if args.json:
        print(json.dumps(data, indent=2))
        return 0
    what = source.get("predictions") or f"parser {source['parser']} (prompts {source['prompts']}, {source['votes']} vote(s))"
    print(f"SiGNgapore2D sign understanding: {what}")
    issues = ", ".join(f"{k} {v}" for k, v in data["issues"].items()) or "none"
    print(f"  {data['signs']} signs scored (skipped {data['skipped']['unreadable']} without labels, "
          f"{data['skipped']['excluded']} excluded); bad input, scored empty: {issues}")
    print(f"  {'metric (%)':<22} {'hard':>6} {'soft':>6}")
    for key, label in _METRICS:
        print(f"  {label:<22} {_pct(data['hard'][key])} {_pct(data['soft'][key])}")
    for note in data["notes"]:
        print(f"  note: {note}")
    if args.out:
        written = "summary.json, report.md, signs.jsonl" + (", predictions.json" if predictions is not None else "")
        print(f"  wrote {written} to {args.out}")
    return 0


def _add_eval_signs_arguments(ev: argparse.ArgumentParser) -> None:
    ev.add_argument("ground_truth", metavar="GT.json", help="the ground-truth annotation file (a list of imagePath + annotation)")
    ev.add_argument("--images", default=None, metavar="DIR",
                    help="folder of the photos that imagePath names (default: images/ beside GT.json); needed with a parser")
    ev.add_argument("--exclude", default=None, metavar="FILE",
                    help="exclusion list, one crop name <image stem>_<i><ext> per line (the authors use "
                         "gt/recognition-exclude-imgs.txt); default: none")
    ev.add_argument("--predictions", default=None, metavar="FILE",
                    help="score this result file ([{frame_path, 'voted response'}]) instead of running a parser")
    ev.add_argument("--parser", default=None, choices=["offline", "vlm", "agrawal", "reasonnav"],
                    help="read the crops with this parser (default: offline, when --predictions is not given)")
    add_prompts_argument(ev)
    ev.add_argument("--votes", type=int, default=1,
                    help="reads per sign, combined by majority as the authors' 'voted response' (VLM with --no-cache; default: 1)")
    ev.add_argument("--margin", type=float, default=0.05,
                    help="fraction of the box size added on every side of a crop (default: 0.05)")
    ev.add_argument("--out", default=None, metavar="DIR",
                    help="write summary.json, report.md (per-sign rows, worst failures), signs.jsonl and, with a parser, "
                         "predictions.json (the authors' format) here")
    ev.add_argument("--json", action="store_true", help='print {"signs": N, "hard": {...}, "soft": {...}, ...}')
    ev.add_argument("--jobs", type=int, default=1,
                    help="parallel workers reading the photos with --parser, one task per photo; results do not depend on it")
    add_executor_arguments(ev)
    add_vlm_arguments(ev)
    ev.set_defaults(func=_cmd_eval_signs)


def add_parsers(sub: LazySubcommands) -> None:
    """Add the ``eval-signs`` command."""
    sub.add_parser(
        "eval-signs",
        help="score sign reading on SiGNgapore2D (the authors' real-photo benchmark) by its own rules",
        description=(
            "Score sign understanding as the Sign-Understanding benchmark's evaluation script does: per sign, text "
            "and symbol labels are normalised (upper case, no spaces; directions containing DOWN or AND dropped; "
            "'mixed' entries added to both), locations are matched verbatim, then (soft) text by similarity, and "
            "the micro precision, recall and sign accuracy are printed for hard and soft matching. With --predictions "
            "a result file in the authors' format is scored; otherwise a parser reads each sign's crop (its box "
            "plus a margin), our instructions are mapped onto the benchmark's directions (forward -> straight, "
            "forward-left -> straight-left, backwards -> down, structures -> S 'UP ESCALATOR' ...), and the "
            "predictions are written in the authors' format and scored. A sign with a missing image, an unusable "
            "box, an unparsable or missing prediction is counted and scored as empty, never as right."
        ),
        epilog=(
            "Examples: signscene eval-signs gt/gt_annotation.json --images images --exclude "
            "gt/recognition-exclude-imgs.txt --out runs/sg2d-offline;  signscene eval-signs gt/gt_annotation.json "
            "--exclude gt/recognition-exclude-imgs.txt --predictions recognition_results/gemini/recogntion_results.json "
            "--json;  signscene eval-signs gt/gt_annotation.json --images images --parser vlm --vlm openai:gpt-5 "
            "--prompts paper --votes 5 --no-cache. Fetching the data: see the README."
        ),
        arguments=_add_eval_signs_arguments,
    )
