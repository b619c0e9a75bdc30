"""The ``vlm-check`` command: try a VLM server with one parse and one grounding request.

The probes go through the pipeline's own code: the parse through
:class:`~signscene.signs.vlm_parser.VLMSignParser` (the symbol dictionary turn and the sign
image: two images, the parse JSON schema), the grounding through
:class:`~signscene.reason.vlm.VLMReasoner` (the rendered map and the grounding prompt). The
diagnosis lives in :mod:`signscene.vlm.check`.
"""

from __future__ import annotations

import argparse
import json
import os
import textwrap
from typing import TYPE_CHECKING

import numpy as np

from signscene.cli.lazy import LazySubcommands

if TYPE_CHECKING:
    from signscene.map.render import TopDownMap
    from signscene.vlm import VLM
    from signscene.vlm.check import Probe

EXAMPLES = """\
Examples:
  signscene vlm-check openai:Qwen/Qwen2.5-VL-7B-Instruct@http://127.0.0.1:8000/v1     (vLLM)
  signscene vlm-check openai:qwen2.5vl:7b@http://127.0.0.1:11434/v1                  (Ollama)
  signscene vlm-check openai:local@http://127.0.0.1:8080/v1 --json                   (llama-server)

What it tells apart, and the fix it prints:
  two images     vLLM serves one image per prompt by default: --limit-mm-per-prompt '{"image":2}'
  no vision      llama-server loaded the model without its projector: --mmproj MMPROJ.gguf
  schema ignored the reply does not validate against the request's JSON schema
  context cut    Ollama cut the prompt to its context length: OLLAMA_CONTEXT_LENGTH / num_ctx
                 (vLLM --max-model-len, llama-server -c)
  too slow       no reply within the timeout build and bench use (10 s parse, 60 s grounding)
  unreachable    nothing listens at the spec's address

Exit status 0 only when both requests worked. Nothing is read from or written to the reply cache.
"""

_SIGN_TEXT = "Exit A"


def _sign_image() -> np.ndarray:
    """A 480x160 board: a left arrow and "Exit A", white on green (what a parse should read)."""
    from PIL import Image, ImageDraw, ImageFont

    from signscene.assets.fonts import font_path

    image = Image.new("RGB", (480, 160), (0, 102, 68))
    draw = ImageDraw.Draw(image)
    draw.polygon([(30, 80), (80, 35), (80, 62), (135, 62), (135, 98), (80, 98), (80, 125)], fill="white")
    draw.text((165, 80), _SIGN_TEXT, fill="white", anchor="lm", font=ImageFont.truetype(str(font_path(bold=True)), 64))
    return np.asarray(image)


def _map() -> TopDownMap:
    """A sign-centric map with three candidates: A to the left, B ahead, C to the right."""
    from PIL import Image, ImageDraw, ImageFont

    from signscene.assets.fonts import font_path
    from signscene.map.render import Candidate, MapFrame, TopDownMap

    frame = MapFrame(width=400, height=400, metres_per_px=0.025)
    image = Image.new("RGB", (frame.width, frame.height), (235, 235, 235))
    draw = ImageDraw.Draw(image)
    draw.rectangle((160, 0, 240, 240), fill=(170, 200, 170))  # the corridor ahead
    draw.rectangle((0, 160, 400, 240), fill=(170, 200, 170))  # the cross corridor
    draw.rectangle((190, 190, 210, 210), fill=(200, 40, 40))  # the sign
    font = ImageFont.truetype(str(font_path(bold=True)), 28)
    candidates = []
    for label, xy in (("A", (0.0, 4.5)), ("B", (4.5, 0.0)), ("C", (0.0, -4.5))):
        col, row = frame.to_pixel(np.array(xy))[0]
        draw.ellipse((col - 20, row - 20, col + 20, row + 20), fill=(30, 80, 200))
        draw.text((col, row), label, fill="white", anchor="mm", font=font)
        candidates.append(Candidate(label=label, xy_sign=xy, world=(xy[0], xy[1], 0.0), pixel=(float(col), float(row))))
    return TopDownMap(
        sign_id=0, world_from_sign=np.eye(4), frame=frame, image=np.asarray(image), candidates=tuple(candidates),
        structures=(), polygon_sign=np.zeros((0, 2)), floor_z=0.0,
    )


def parse_probe() -> Probe:
    """The parse request of :class:`VLMSignParser` (signscene prompts) on a test board."""
    from signscene.signs.vlm_parser import SIGNSCENE_PROMPTS, VLMSignParser
    from signscene.vlm.check import Outcome, Probe

    def send(vlm: VLM) -> Outcome:
        # A fixed reply to the dictionary turn: the real parser asks it once per run and reuses it;
        # the check sends only the request every sign gets (dictionary turn, reply, sign image).
        parser = VLMSignParser(vlm, prompts=SIGNSCENE_PROMPTS, repair_attempts=0,
                               in_context_reply="I have read the symbol dictionary and will use its labels.")
        result = parser.parse(_sign_image())
        if result.failures:
            return Outcome(rejected=result.failures[0])
        read = ", ".join(f"{c.location} -> {c.instruction.value}" for c in result.cues) or "no cues"
        return Outcome(note=f"read {read} (the test board says {_SIGN_TEXT!r}, left)")

    return Probe(name="parse", send=send)


def ground_probe() -> Probe:
    """The grounding request of :class:`VLMReasoner` on a map whose answer for 'Exit A, left' is A."""
    from signscene.instructions import Instruction
    from signscene.reason.vlm import VLMReasoner
    from signscene.vlm.check import Outcome, Probe

    def send(vlm: VLM) -> Outcome:
        decision = VLMReasoner(vlm, repair=False).decide(_map(), location=_SIGN_TEXT, instruction=Instruction.LEFT)
        if decision.failure == "vlm_invalid_reply":
            return Outcome(rejected=decision.reason)
        if decision.answer is None:
            return Outcome()
        return Outcome(note=f"answered {decision.answer} (the test map's answer is A)")

    return Probe(name="ground", send=send)


def _cmd_vlm_check(args: argparse.Namespace) -> int:
    from signscene.errors import ConfigError
    from signscene.vlm import Purpose, RetryPolicy, create_vlm
    from signscene.vlm.check import check_vlm, format_report
    from signscene.vlm.registry import VLM_ENV

    spec = args.spec or os.environ.get(VLM_ENV, "").strip()
    if not spec:
        raise ConfigError(f"vlm-check needs a SPEC (e.g. openai:MODEL@http://127.0.0.1:8000/v1) or ${VLM_ENV}")
    timeouts = {Purpose.PARSE: args.parse_timeout_s, Purpose.GROUND: args.ground_timeout_s}
    vlm = create_vlm(spec, no_cache=True, retry=RetryPolicy(max_attempts=1),
                     parse_timeout_s=args.parse_timeout_s, ground_timeout_s=args.ground_timeout_s)
    report = check_vlm(vlm, (parse_probe(), ground_probe()), timeouts_s=timeouts)
    print(json.dumps(report.to_json_dict(), indent=2) if args.json else format_report(report))
    return 0 if report.ok else 1


def _add_vlm_check_arguments(check: argparse.ArgumentParser) -> None:
    from signscene.vlm.request import DEFAULT_TIMEOUTS_S, Purpose

    check.add_argument(
        "spec", nargs="?", default=None, metavar="SPEC",
        help="provider:model[@base_url], as --vlm takes it (default: $SIGNSCENE_VLM)",
    )
    check.add_argument(
        "--parse-timeout-s", type=float, default=DEFAULT_TIMEOUTS_S[Purpose.PARSE], metavar="S",
        help=f"timeout of the parse request, seconds (default: {DEFAULT_TIMEOUTS_S[Purpose.PARSE]:g}, as build uses)",
    )
    check.add_argument(
        "--ground-timeout-s", type=float, default=DEFAULT_TIMEOUTS_S[Purpose.GROUND], metavar="S",
        help=f"timeout of the grounding request, seconds (default: {DEFAULT_TIMEOUTS_S[Purpose.GROUND]:g})",
    )
    check.add_argument("--json", action="store_true", help="print one JSON object: spec, ok, and per probe its problem and fix")
    check.set_defaults(func=_cmd_vlm_check)


def add_parsers(sub: LazySubcommands) -> None:
    """Add the ``vlm-check`` command."""
    sub.add_parser(
        "vlm-check",
        help="try a VLM server with one parse and one grounding request; say what fails and how to fix it",
        description=textwrap.fill(
            "Send a VLM the two requests the pipeline sends: a sign parse (the symbol dictionary and a sign, two "
            "images, a JSON schema for the reply) and a grounding (a rendered map, answer one of its letters). "
            "Each goes through the real parser and reasoner, once, without the reply cache and without retries. "
            "A failure is named with its fix.",
            width=88,
        ),
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
        arguments=_add_vlm_check_arguments,
    )
