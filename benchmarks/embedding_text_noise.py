"""Regularising the text head (embedding noise, weight decay): leave-one-caption-out validation.

    python benchmarks/embedding_text_noise.py [--checkpoint padl/data/checkpoints/embedding]

The motion encoder of the checkpoint is kept fixed. For each noise level, a
fresh text head is trained as in `padl embed train` (batches of 32 clips, one
random caption each, loss 1 - cos to the latent of a random window of the clip,
Adam 3e-4, 2500 steps) on all captions but one per clip, and scored on the
held-out captions (top-1 / top-3 retrieval among all clips). Every caption is
held out once (4 folds). The paraphrase file is never used here.
"""

from __future__ import annotations

import argparse
import json

import torch
import torch.nn.functional as F

from padl.embedding.features import clip_features, clip_windows
from padl.embedding.model import TextHead
from padl.embedding.space import SkillSpace
from padl.motion.dataset import load_dataset
from padl.motion.library import MotionLibrary


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--checkpoint", default=None)
    parser.add_argument("--noise", type=float, nargs="+", default=[0.0, 0.05, 0.1, 0.2, 0.3])
    parser.add_argument("--steps", type=int, default=2500)
    parser.add_argument("--weight-decay", type=float, nargs="+", default=[0.0])
    args = parser.parse_args()
    space = SkillSpace.load(args.checkpoint)
    dataset = load_dataset()
    library = MotionLibrary(dataset)
    feats = clip_features(library, space.model.cfg.rate)
    with torch.no_grad():
        windows = [space.model.encoder(*clip_windows(space.model.normalize(f), space.model.cfg.window)) for f in feats]
    clip_latents = space.clip_latents
    captions = [e.captions for e in dataset.clips]
    emb = [space.text_encoder.encode(c) for c in captions]
    for sigma, wd in [(s, w) for s in args.noise for w in args.weight_decay]:
        hits1 = hits3 = total = 0
        for fold in range(4):
            g = torch.Generator().manual_seed(fold)
            torch.manual_seed(fold)
            head = TextHead(emb[0].shape[1], space.model.cfg)
            opt = torch.optim.AdamW(head.parameters(), lr=3e-4, weight_decay=wd)
            train = [[k for k in range(len(c)) if k != fold % len(c)] for c in captions]
            for _ in range(args.steps):
                clips = torch.randint(0, len(captions), (32,), generator=g)
                e = torch.stack([emb[c][train[c][int(torch.randint(0, len(train[c]), (1,), generator=g))]] for c in clips.tolist()])
                if sigma:
                    e = F.normalize(e + sigma * torch.randn(e.shape, generator=g) / e.shape[1] ** 0.5 * 1.0, dim=-1)
                z = torch.stack([windows[c][int(torch.randint(0, len(windows[c]), (1,), generator=g))] for c in clips.tolist()])
                loss = (1 - F.cosine_similarity(head(e), z, dim=-1)).mean()
                opt.zero_grad()
                loss.backward()
                opt.step()
            with torch.no_grad():
                for c in range(len(captions)):
                    held = fold % len(captions[c])
                    if fold >= len(captions[c]):
                        continue
                    scores = head(emb[c][held : held + 1]) @ clip_latents.T
                    rank = int((scores[0] > scores[0, c]).sum())
                    hits1 += rank < 1
                    hits3 += rank < 3
                    total += 1
        print(json.dumps({"noise": sigma, "weight_decay": wd, "heldout_top1": round(hits1 / total, 4), "heldout_top3": round(hits3 / total, 4),
                          "heldout_captions": total}), flush=True)


if __name__ == "__main__":
    main()
