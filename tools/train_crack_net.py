"""Train the small crack/defect segmentation net shipped as eyehand/inspect/data/crack_net.onnx.

Training-only tool: needs PyTorch (CPU), which is never a runtime dependency of eyehand.
Install it with ``pip install torch==2.13.0`` and run from the repository root::

    python tools/train_crack_net.py --datasets ../shared/datasets --minutes 25

Only the **dev** split of each dataset is read (``eyehand.datasets.folder.split_of``); the
test split is what ``inspect eval --split test`` reports. The network sees one gray channel
normalised as in :func:`eyehand.inspect.learned.preprocess`, so the same weights serve
colour and gray images. magnetic_tile is drawn half the time (its small, faint defects
are the hardest), the other two sets a quarter each; in magnetic_tile half of the
draws are defect-free tiles so that the net learns to stay quiet on clean surfaces
(the image-level decision). The net works at half resolution from its first layer (early
downsampling keeps a 512x512 image under 50 ms on one core) and its logits are upsampled
bilinearly back to full size.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import cv2
import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

from eyehand.datasets.folder import load_folder_dataset, read_sample
from eyehand.inspect.learned import PAD_MULTIPLE, preprocess

DATASETS = ("crackforest", "masonry_dais", "magnetic_tile")
WIDTHS = (12, 24, 32, 48)


def conv_bn(c_in: int, c_out: int, stride: int = 1) -> nn.Sequential:
    return nn.Sequential(
        nn.Conv2d(c_in, c_out, 3, stride=stride, padding=1, bias=False),
        nn.BatchNorm2d(c_out),
        nn.ReLU(inplace=True),
    )


class CrackNet(nn.Module):
    """Four-level encoder/decoder; additive skips (cheaper than concatenation)."""

    def __init__(self, widths: tuple[int, ...] = WIDTHS) -> None:
        super().__init__()
        w1, w2, w3, w4 = widths
        self.enc1 = nn.Sequential(conv_bn(1, w1, 2), conv_bn(w1, w1))        # H/2
        self.enc2 = nn.Sequential(conv_bn(w1, w2, 2), conv_bn(w2, w2))       # H/4
        self.enc3 = nn.Sequential(conv_bn(w2, w3, 2), conv_bn(w3, w3))       # H/8
        self.enc4 = nn.Sequential(conv_bn(w3, w4, 2), conv_bn(w4, w4))       # H/16
        self.lat3 = nn.Conv2d(w4, w3, 1)
        self.dec3 = conv_bn(w3, w3)
        self.lat2 = nn.Conv2d(w3, w2, 1)
        self.dec2 = conv_bn(w2, w2)
        self.lat1 = nn.Conv2d(w2, w1, 1)
        self.dec1 = conv_bn(w1, w1)
        self.head = nn.Conv2d(w1, 1, 1)

    @staticmethod
    def _up(x: torch.Tensor) -> torch.Tensor:
        return F.interpolate(x, scale_factor=2.0, mode="bilinear", align_corners=False)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        s1 = self.enc1(x)
        s2 = self.enc2(s1)
        s3 = self.enc3(s2)
        s4 = self.enc4(s3)
        d3 = self.dec3(self.lat3(self._up(s4)) + s3)
        d2 = self.dec2(self.lat2(self._up(d3)) + s2)
        d1 = self.dec1(self.lat1(self._up(d2)) + s1)
        return self._up(self.head(d1))  # logits at full resolution


def load_dev(root: Path) -> dict[str, list[tuple[np.ndarray, np.ndarray]]]:
    """Gray float images (preprocessed) and float masks of the dev split of each set."""
    data: dict[str, list] = {}
    for name in DATASETS:
        ds = load_folder_dataset(root / name, split="dev")
        pairs = []
        for sample in ds.samples:
            image, mask = read_sample(sample)
            pairs.append((preprocess(image), mask.astype(np.float32), sample.label))
        data[name] = pairs
    return data


def random_crop(x: np.ndarray, y: np.ndarray, size: int, rng: np.random.Generator):
    h, w = x.shape
    if h < size or w < size:
        ph, pw = max(0, size - h), max(0, size - w)
        x = np.pad(x, ((0, ph), (0, pw)), mode="reflect")
        y = np.pad(y, ((0, ph), (0, pw)), mode="reflect")
        h, w = x.shape
    r, c = rng.integers(0, h - size + 1), rng.integers(0, w - size + 1)
    x, y = x[r:r + size, c:c + size], y[r:r + size, c:c + size]
    k = int(rng.integers(0, 4))
    x, y = np.rot90(x, k), np.rot90(y, k)
    if rng.random() < 0.5:
        x, y = x[:, ::-1], y[:, ::-1]
    # Contrast and brightness jitter on the already centred image.
    x = x * rng.uniform(0.7, 1.4) + rng.normal(0.0, 0.1)
    return np.ascontiguousarray(x), np.ascontiguousarray(y)


def draw_batch(data, batch: int, size: int, rng: np.random.Generator, free_share: float):
    xs, ys = [], []
    for _ in range(batch):
        name = DATASETS[min(2, int(rng.integers(0, len(DATASETS) + 1)))]
        pairs = data[name]
        if name == "magnetic_tile":
            # Magnetic-tile defects are the hardest; it gets a double share of draws.
            free = rng.random() < free_share
            pool = [p for p in pairs if (p[2] == "Free") == free]
            x, y, _ = pool[int(rng.integers(0, len(pool)))]
        else:
            x, y, _ = pairs[int(rng.integers(0, len(pairs)))]
        cx, cy = random_crop(x, y, size, rng)
        xs.append(cx)
        ys.append(cy)
    return torch.from_numpy(np.stack(xs)[:, None]), torch.from_numpy(np.stack(ys)[:, None])


def loss_fn(logits: torch.Tensor, target: torch.Tensor, pos_weight: float) -> torch.Tensor:
    """BCE (positive pixels up-weighted, cracks are ~3 % of pixels) plus soft Dice."""
    bce = F.binary_cross_entropy_with_logits(logits, target,
                                             pos_weight=torch.tensor(pos_weight))
    prob = torch.sigmoid(logits)
    inter = (prob * target).sum()
    dice = 1 - (2 * inter + 1) / (prob.sum() + target.sum() + 1)
    return bce + dice


def export_onnx(model: nn.Module, path: Path) -> None:
    model.eval()
    dummy = torch.zeros(1, 1, 256, 256)
    path.parent.mkdir(parents=True, exist_ok=True)
    torch.onnx.export(
        model, dummy, str(path), input_names=["image"], output_names=["logits"],
        opset_version=13, dynamo=False,
        dynamic_axes={"image": {2: "h", 3: "w"}, "logits": {2: "h", 3: "w"}},
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--datasets", type=Path, default=Path("../shared/datasets"))
    parser.add_argument("--out", type=Path,
                        default=Path("src/eyehand/inspect/data/crack_net.onnx"))
    parser.add_argument("--minutes", type=float, default=25.0, help="wall-clock budget")
    parser.add_argument("--max-steps", type=int, default=100000)
    parser.add_argument("--batch", type=int, default=12)
    parser.add_argument("--crop", type=int, default=160)
    parser.add_argument("--lr", type=float, default=3e-3)
    # One thread: on the shared 2-core machine two OpenMP threads ran 8x slower than one
    # (barrier waits whenever another job holds a core).
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--pos-weight", type=float, default=2.0)
    parser.add_argument("--free-share", type=float, default=0.5,
                        help="share of magnetic_tile draws that are defect-free tiles")
    args = parser.parse_args(argv)

    torch.manual_seed(args.seed)
    torch.set_num_threads(args.threads)
    rng = np.random.default_rng(args.seed)
    assert args.crop % PAD_MULTIPLE == 0
    t0 = time.perf_counter()
    data = load_dev(args.datasets)
    print({k: len(v) for k, v in data.items()}, file=sys.stderr)

    model = CrackNet()
    n_params = sum(p.numel() for p in model.parameters())
    opt = torch.optim.AdamW(model.parameters(), lr=args.lr, weight_decay=1e-4)
    budget = args.minutes * 60.0
    step, running = 0, None
    t_train = time.perf_counter()
    model.train()
    while step < args.max_steps:
        elapsed = time.perf_counter() - t_train
        if elapsed > budget:
            break
        # Cosine decay over the wall-clock budget: the schedule ends with the time.
        for g in opt.param_groups:
            g["lr"] = args.lr * 0.5 * (1 + np.cos(np.pi * min(1.0, elapsed / budget)))
        x, y = draw_batch(data, args.batch, args.crop, rng, args.free_share)
        loss = loss_fn(model(x), y, args.pos_weight)
        opt.zero_grad()
        loss.backward()
        opt.step()
        running = loss.item() if running is None else 0.98 * running + 0.02 * loss.item()
        step += 1
        if step % 100 == 0:
            print(f"step {step} loss {running:.4f} t {elapsed:.0f}s", file=sys.stderr)
    train_s = time.perf_counter() - t_train
    export_onnx(model, args.out)
    meta = {
        "steps": step, "batch": args.batch, "crop": args.crop, "lr": args.lr,
        "threads": args.threads, "seed": args.seed, "params": n_params,
        "pos_weight": args.pos_weight, "free_share": args.free_share,
        "train_seconds": round(train_s, 1),
        "total_seconds": round(time.perf_counter() - t0, 1),
        "final_loss": running, "onnx_bytes": args.out.stat().st_size,
        "torch": torch.__version__, "opencv": cv2.__version__,
        "dev_images": {k: len(v) for k, v in data.items()},
    }
    args.out.with_suffix(".json").write_text(json.dumps(meta, indent=2) + "\n")
    print(json.dumps(meta), file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
