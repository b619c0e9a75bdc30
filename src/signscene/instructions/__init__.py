"""The navigational instruction vocabulary: the only values a sign parser may output.

The vocabulary is the paper's 20-symbol dictionary (appendix B, "Labels for symbol
dictionary"), plus ``locational`` ("you are here": zone, floor or building names) and one
extension of ours, ``lift``: lifts are a navigational structure in the paper's text and
grounding prompt but have no symbol in its dictionary.

Each member carries its meaning as data (:class:`InstructionMeaning`). Directions are
bearings in the **sign frame**: +x is the reader's forward (into the sign face), +y the
reader's left, +z up, so a bearing is measured counter-clockwise seen from above, from
forward (0) towards left (+pi/2). Bearings are in radians, in (-pi, pi].

Modules: :mod:`~signscene.instructions.vocabulary` (the members and their meanings) and
:mod:`~signscene.instructions.labels` (the numbered symbol dictionary, the parse prompt's keys,
reading a label from a model's reply).

Example:
    >>> round(Instruction.FORWARD_LEFT.meaning.bearing_rad, 4)  # pi / 4: ahead and to the left
    0.7854
    >>> parse_instruction("Backward Left")
    <Instruction.BACKWARDS_LEFT: 'backwards-left'>
"""

from signscene.instructions.labels import (
    EXTENSIONS,
    PAPER_DICTIONARY,
    PARSE_KEYS,
    dictionary,
    dictionary_labels_json,
    parse_instruction,
)
from signscene.instructions.vocabulary import (
    Instruction,
    InstructionKind,
    InstructionMeaning,
    StructureClass,
    all_directional_instructions,
    as_instruction,
    bearing,
    is_arrow,
    is_compound,
    is_directional,
    is_structure,
    meaning,
    structure_class,
)

__all__ = [
    "EXTENSIONS",
    "PAPER_DICTIONARY",
    "PARSE_KEYS",
    "Instruction",
    "InstructionKind",
    "InstructionMeaning",
    "StructureClass",
    "all_directional_instructions",
    "as_instruction",
    "bearing",
    "dictionary",
    "dictionary_labels_json",
    "is_arrow",
    "is_compound",
    "is_directional",
    "is_structure",
    "meaning",
    "parse_instruction",
    "structure_class",
]
