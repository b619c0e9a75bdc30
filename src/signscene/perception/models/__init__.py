"""Learned perception backends (the ``[models]`` extra: torch + transformers).

GroundingDINO and OWLv2 detect signs and structures, SAM2 refines boxes into masks and
segments paths from bottom-of-image point prompts, Depth Anything (metric) estimates depth
and aligns it to sensor depth. Weights are loaded only from local folders (see
:mod:`signscene.perception.models.common`). Nothing here is imported by
``signscene.perception``; the registry imports a module when its backend is created.
"""
