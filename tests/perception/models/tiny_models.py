"""Tiny randomly initialised models saved as local model folders (import as `tiny_models`).

Each builder makes a small config of the real architecture, initialises it with a fixed
torch seed, and saves model *and* processor (tokenizer, image processor) with
``save_pretrained``, so the backends load them exactly like downloaded weights.
"""

from __future__ import annotations

import json
from pathlib import Path

import torch
from transformers import (
    BertConfig,
    BertTokenizerFast,
    CLIPTokenizer,
    DepthAnythingConfig,
    DepthAnythingForDepthEstimation,
    Dinov2Config,
    GroundingDinoConfig,
    GroundingDinoForObjectDetection,
    GroundingDinoProcessor,
    Owlv2Config,
    Owlv2ForObjectDetection,
    Owlv2Processor,
    Sam2Config,
    Sam2HieraDetConfig,
    Sam2MaskDecoderConfig,
    Sam2Model,
    Sam2PromptEncoderConfig,
    Sam2VisionConfig,
)
from transformers.models.dpt.image_processing_pil_dpt import DPTImageProcessorPil
from transformers.models.grounding_dino.image_processing_pil_grounding_dino import GroundingDinoImageProcessorPil
from transformers.models.owlv2.image_processing_pil_owlv2 import Owlv2ImageProcessorPil

WORDS = ["sign", "escalator", "stairs", "lift", "travelator", "elevator", "a", "photo", "of"]
GROUNDING_DINO_SIZE = {"shortest_edge": 64, "longest_edge": 96}
"""The tiny GroundingDINO processor's resize (unlike any test image's size)."""
OWLV2_SIZE = 32
SAM2_SIZE = 64
DEPTH_SIZE = 28
MAX_DEPTH_M = 20


def save_grounding_dino(folder: Path) -> Path:
    vocab = {w: i for i, w in enumerate(["[PAD]", "[UNK]", "[CLS]", "[SEP]", "[MASK]", ".", *WORDS])}
    tokenizer = BertTokenizerFast(vocab=vocab, do_lower_case=True)
    config = GroundingDinoConfig(
        backbone_config={
            "model_type": "swin", "image_size": 64, "patch_size": 4, "embed_dim": 8, "depths": [1, 1, 1, 1],
            "num_heads": [1, 1, 1, 1], "window_size": 4, "out_indices": [2, 3, 4],
        },
        text_config=BertConfig(
            vocab_size=len(vocab), hidden_size=32, num_hidden_layers=1, num_attention_heads=2, intermediate_size=32,
            max_position_embeddings=64,
        ),
        num_queries=12, encoder_layers=1, decoder_layers=2, d_model=32, encoder_ffn_dim=32, decoder_ffn_dim=32,
        encoder_attention_heads=2, decoder_attention_heads=2, max_text_len=32, encoder_n_points=2, decoder_n_points=2,
    )
    torch.manual_seed(0)
    GroundingDinoForObjectDetection(config).save_pretrained(folder)
    image_processor = GroundingDinoImageProcessorPil(size=dict(GROUNDING_DINO_SIZE))
    GroundingDinoProcessor(image_processor=image_processor, tokenizer=tokenizer).save_pretrained(folder)
    return folder


def save_owlv2(folder: Path) -> Path:
    specials = ["<|startoftext|>", "<|endoftext|>"]
    letters = [chr(c) for c in range(ord("a"), ord("z") + 1)]
    vocab = {w: i for i, w in enumerate(specials + letters + [c + "</w>" for c in letters] + [w + "</w>" for w in WORDS])}
    tokenizer = CLIPTokenizer(vocab=vocab, merges=[], model_max_length=16)
    text = {
        "vocab_size": len(vocab), "hidden_size": 16, "intermediate_size": 32, "num_hidden_layers": 1,
        "num_attention_heads": 2, "max_position_embeddings": 16, "bos_token_id": 0, "eos_token_id": 1, "pad_token_id": 1,
    }
    vision = {"hidden_size": 16, "intermediate_size": 32, "num_hidden_layers": 1, "num_attention_heads": 2,
              "image_size": OWLV2_SIZE, "patch_size": 8}
    torch.manual_seed(0)
    Owlv2ForObjectDetection(Owlv2Config(text_config=text, vision_config=vision, projection_dim=16)).save_pretrained(folder)
    image_processor = Owlv2ImageProcessorPil(size={"height": OWLV2_SIZE, "width": OWLV2_SIZE})
    Owlv2Processor(image_processor=image_processor, tokenizer=tokenizer).save_pretrained(folder)
    return folder


def save_sam2(folder: Path, *, seed: int = 0) -> Path:
    hiera = Sam2HieraDetConfig(
        hidden_size=8, num_attention_heads=1, image_size=[SAM2_SIZE, SAM2_SIZE], blocks_per_stage=[1, 1, 2, 1],
        embed_dim_per_stage=[8, 16, 32, 64], num_attention_heads_per_stage=[1, 1, 1, 1], window_size_per_stage=[4, 4, 4, 4],
        global_attention_blocks=[3], window_positional_embedding_background_size=[2, 2],
    )
    vision = Sam2VisionConfig(
        backbone_config=hiera, backbone_channel_list=[64, 32, 16, 8], backbone_feature_sizes=[[16, 16], [8, 8], [4, 4]],
        fpn_hidden_size=32,
    )
    config = Sam2Config(
        vision_config=vision,
        prompt_encoder_config=Sam2PromptEncoderConfig(hidden_size=32, image_size=SAM2_SIZE, patch_size=16, mask_input_channels=4),
        mask_decoder_config=Sam2MaskDecoderConfig(hidden_size=32, mlp_dim=64, num_attention_heads=2, iou_head_hidden_dim=32),
    )
    torch.manual_seed(seed)
    Sam2Model(config).save_pretrained(folder)
    # Sam2ImageProcessor needs torchvision; write its config as the hub folders have it.
    (folder / "preprocessor_config.json").write_text(json.dumps({
        "image_processor_type": "Sam2ImageProcessorFast", "size": {"height": SAM2_SIZE, "width": SAM2_SIZE},
        "image_mean": [0.485, 0.456, 0.406], "image_std": [0.229, 0.224, 0.225],
    }))
    return folder


def save_depth_anything(folder: Path, *, depth_type: str = "metric") -> Path:
    backbone = Dinov2Config(
        hidden_size=16, num_hidden_layers=4, num_attention_heads=2, intermediate_size=32, image_size=DEPTH_SIZE,
        patch_size=14, out_features=["stage1", "stage2", "stage3", "stage4"], reshape_hidden_states=False,
        initializer_range=0.2,
    )
    config = DepthAnythingConfig(
        backbone_config=backbone, reassemble_hidden_size=16, neck_hidden_sizes=[8, 16, 16, 16], fusion_hidden_size=8,
        head_hidden_size=8, depth_estimation_type=depth_type, max_depth=MAX_DEPTH_M, patch_size=14,
        initializer_range=0.2,
    )
    torch.manual_seed(0)
    # initializer_range=0.2: with the usual 0.02 the tiny model's depth is sigmoid(0) * max_depth everywhere.
    DepthAnythingForDepthEstimation(config).save_pretrained(folder)
    DPTImageProcessorPil(
        size={"height": DEPTH_SIZE, "width": DEPTH_SIZE}, keep_aspect_ratio=True, ensure_multiple_of=14, do_pad=False
    ).save_pretrained(folder)
    return folder


def save_all(models_dir: Path) -> Path:
    """Every tiny model under its backend's default folder name."""
    save_grounding_dino(models_dir / "grounding-dino-tiny")
    save_owlv2(models_dir / "owlv2-base-patch16-ensemble")
    save_sam2(models_dir / "sam2.1-hiera-tiny")
    save_depth_anything(models_dir / "depth-anything-v2-metric-indoor-small")
    return models_dir
