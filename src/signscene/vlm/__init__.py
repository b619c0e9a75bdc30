"""Vision-language model clients: one protocol, several providers, a shared reply cache.

Example (offline):
    >>> from signscene.vlm import ChoiceOutput, VLMRequest, create_vlm
    >>> vlm = create_vlm("scripted:demo", answers=["[B]"])
    >>> request = VLMRequest.from_parts("Which letter?", purpose="ground", prompt_version="ground-v1",
    ...                                 output=ChoiceOutput(allowed=("A", "B")))
    >>> vlm.generate(request).parsed
    'B'

Providers (the ``[vlm]`` extra; vendor libraries are imported only when a provider is
created): ``openai`` (:class:`~signscene.vlm.openai_vlm.OpenAIVLM`, also vLLM / Ollama /
llama.cpp servers through ``@base_url``), ``gemini``
(:class:`~signscene.vlm.gemini_vlm.GeminiVLM`), ``anthropic``
(:class:`~signscene.vlm.anthropic_vlm.AnthropicVLM`), and ``scripted``
(:class:`~signscene.vlm.scripted.ScriptedVLM`, no network).
"""

from signscene.vlm.base import (
    DEFAULT_TIMEOUTS_S,
    VLM,
    ChoiceOutput,
    ImagePart,
    JsonOutput,
    Message,
    Purpose,
    Role,
    TextPart,
    Usage,
    VLMReply,
    VLMRequest,
    assistant,
    user,
)
from signscene.vlm.cache import CachedReply, ReplayMissError, VLMCache, default_cache_path
from signscene.vlm.call import FailureKind, PreparedCall, RawReply, RetryPolicy, VLMCallError
from signscene.vlm.images import EncodedImage, ImageFormat, encode_image
from signscene.vlm.registry import (
    VLM_ENV,
    VLMSpec,
    create_vlm,
    known_providers,
    parse_spec,
    register_provider,
    unregister_provider,
)
from signscene.vlm.safety import quote_untrusted, sanitize_untrusted, untrusted_blocks
from signscene.vlm.scripted import ScriptedVLM
from signscene.vlm.validate import parse_json_reply, validate_choice, validate_json_reply

__all__ = [
    "DEFAULT_TIMEOUTS_S",
    "VLM",
    "VLM_ENV",
    "CachedReply",
    "ChoiceOutput",
    "EncodedImage",
    "FailureKind",
    "ImageFormat",
    "ImagePart",
    "JsonOutput",
    "Message",
    "PreparedCall",
    "Purpose",
    "RawReply",
    "ReplayMissError",
    "RetryPolicy",
    "Role",
    "ScriptedVLM",
    "TextPart",
    "Usage",
    "VLMCache",
    "VLMCallError",
    "VLMReply",
    "VLMRequest",
    "VLMSpec",
    "assistant",
    "create_vlm",
    "default_cache_path",
    "encode_image",
    "known_providers",
    "parse_json_reply",
    "parse_spec",
    "quote_untrusted",
    "register_provider",
    "sanitize_untrusted",
    "unregister_provider",
    "untrusted_blocks",
    "user",
    "validate_choice",
    "validate_json_reply",
]
