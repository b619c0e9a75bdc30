"""Train the offline parser's symbol classifier and write ``signs/models/symbols.npz``.

Training images come only from the training pool: procedurally varied artwork
(:mod:`signscene.signs.symbol_art`) and the reference dictionary artwork
(:mod:`signscene.assets.symbols`), never from the simulator's artwork, which the benchmark paints.
Each sample is drawn, distorted and binarised as a rectified camera view would be
(:func:`~signscene.signs.symbol_art.augment_mask`; ``--photo-share`` of them degraded as a
whole handheld photo is: motion blur, defocus, uneven light, noise, JPEG, a second
resampling, :func:`~signscene.signs.symbol_art.photo_degrade`), then turned into the
network's input (:func:`~signscene.signs.classify.shape_input`).

Needs torch (``pip install 'signscene[models]'`` or ``pip install torch``); about 10
minutes on two CPU cores with the defaults. The result is deterministic for a seed and
a torch version on one machine.

Usage:
    python tools/train_symbol_classifier.py [--samples 160000] [--epochs 12] [--seed 0] [--photo-share 0.6]
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import time
from pathlib import Path

import numpy as np

from signscene.instructions import Instruction
from signscene.signs.classify import CLASS_NAMES, INPUT_PX, shape_input
from signscene.signs.symbol_art import PHOTO_SHARE, augment_mask, random_clutter_mask, random_symbol_mask
from signscene.assets.symbols import draw_symbol

_OUT = Path(__file__).resolve().parents[1] / "src" / "signscene" / "signs" / "models" / "symbols.npz"
_NONE = len(CLASS_NAMES) - 1
_NONE_SHARE = 0.25
_REFERENCE_SHARE = 0.12
_HARD = {"stairs", "up-stairs", "down-stairs", "escalator", "up-escalator", "down-escalator", "travelator", "lift"}
_CLASS_WEIGHTS = np.asarray([1.6 if c in _HARD else 1.0 for c in CLASS_NAMES[:-1]]) / sum(1.6 if c in _HARD else 1.0 for c in CLASS_NAMES[:-1])
"""Pictograms vary more than arrows: they are drawn more often."""


def _sample(rng: np.random.Generator, photo_share: float) -> tuple[np.ndarray, int] | None:
    if rng.random() < _NONE_SHARE:
        label, mask = _NONE, random_clutter_mask(rng)
    else:
        label = int(rng.choice(_NONE, p=_CLASS_WEIGHTS))
        instr = Instruction(CLASS_NAMES[label])
        if rng.random() < _REFERENCE_SHARE:
            size = 128
            alpha = draw_symbol(instr, size, line_width=float(rng.uniform(0.08, 0.2)) * size)[..., 3]
            mask = alpha.astype(np.float32) / 255.0
        else:
            mask = random_symbol_mask(instr, rng)
    seen = augment_mask(mask, rng, photo_share=photo_share)
    # A view that lost most of the drawing (a thin stroke thresholded away) teaches nothing.
    if seen.mean() < 0.35 * float((mask > 0.5).mean()):
        return None
    x = shape_input(seen)
    return None if x is None else (x, label)


def _chunk(args: tuple[int, int, float]) -> tuple[np.ndarray, np.ndarray]:
    seed, count, photo_share = args
    rng = np.random.default_rng(seed)
    xs, ys = [], []
    while len(xs) < count:
        s = _sample(rng, photo_share)
        if s is not None:
            xs.append(s[0])
            ys.append(s[1])
    return np.stack(xs).astype(np.float16), np.asarray(ys, np.int64)


def make_data(samples: int, seed: int, jobs: int, photo_share: float = PHOTO_SHARE) -> tuple[np.ndarray, np.ndarray]:
    per = 2000
    tasks = [(seed * 100_003 + k, min(per, samples - k * per), photo_share) for k in range((samples + per - 1) // per)]
    with multiprocessing.get_context("spawn").Pool(jobs) as pool:
        parts = pool.map(_chunk, tasks)
    return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])


def _net(torch):  # noqa: ANN001, ANN202 - torch is imported lazily
    nn = torch.nn

    class Net(nn.Module):
        def __init__(self) -> None:
            super().__init__()
            self.conv1 = nn.Conv2d(1, 16, 3, padding=1)
            self.conv2 = nn.Conv2d(16, 32, 3, padding=1)
            self.conv3 = nn.Conv2d(32, 64, 3, padding=1)
            self.fc1 = nn.Linear(64 * (INPUT_PX // 8) ** 2, 128)
            self.fc2 = nn.Linear(128, len(CLASS_NAMES))
            self.drop = nn.Dropout(0.3)

        def forward(self, x):  # noqa: ANN001, ANN202
            f = nn.functional
            for conv in (self.conv1, self.conv2, self.conv3):
                x = f.max_pool2d(f.relu(conv(x)), 2)
            x = self.drop(f.relu(self.fc1(x.flatten(1))))
            return self.fc2(x)

    return Net()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--samples", type=int, default=160_000)
    ap.add_argument("--epochs", type=int, default=12)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--photo-share", type=float, default=PHOTO_SHARE, help="share of samples degraded as a whole photo")
    ap.add_argument("--out", type=Path, default=_OUT)
    args = ap.parse_args()
    if not 0.0 <= args.photo_share <= 1.0:
        ap.error(f"--photo-share must be in [0, 1], got {args.photo_share}")
    try:
        import torch
    except ImportError:
        raise SystemExit("training needs torch: pip install 'signscene[models]'") from None
    torch.manual_seed(args.seed)
    torch.set_num_threads(args.jobs)
    t0 = time.perf_counter()
    x, y = make_data(args.samples, args.seed, args.jobs, args.photo_share)
    xv, yv = make_data(max(2000, args.samples // 20), args.seed + 1, args.jobs, args.photo_share)
    t_data = time.perf_counter() - t0
    net = _net(torch)
    opt = torch.optim.AdamW(net.parameters(), lr=2e-3, weight_decay=1e-4)
    steps = args.epochs * ((len(x) + 255) // 256)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=3e-3, total_steps=steps)
    xt = torch.from_numpy(x.astype(np.float32))[:, None]
    yt = torch.from_numpy(y)
    gen = torch.Generator().manual_seed(args.seed)
    for epoch in range(args.epochs):
        net.train()
        order = torch.randperm(len(xt), generator=gen)
        total = 0.0
        for k in range(0, len(order), 256):
            idx = order[k : k + 256]
            loss = torch.nn.functional.cross_entropy(net(xt[idx]), yt[idx], label_smoothing=0.05)
            opt.zero_grad()
            loss.backward()
            opt.step()
            sched.step()
            total += float(loss.detach()) * len(idx)
        net.eval()
        with torch.no_grad():
            pred = net(torch.from_numpy(xv.astype(np.float32))[:, None]).argmax(1).numpy()
        print(json.dumps({"epoch": epoch, "loss": round(total / len(xt), 4), "val_accuracy": round(float((pred == yv).mean()), 4)}), flush=True)
    weights = {k: v.detach().numpy().astype(np.float32) for k, v in net.state_dict().items()}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(args.out, classes=np.asarray(CLASS_NAMES), **weights)
    per_class = {CLASS_NAMES[c]: round(float((pred[yv == c] == c).mean()), 3) for c in range(len(CLASS_NAMES))}
    print(json.dumps({"out": str(args.out), "data_s": round(t_data, 1), "total_s": round(time.perf_counter() - t0, 1), "val_per_class": per_class}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
