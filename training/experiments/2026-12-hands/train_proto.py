#!/usr/bin/python3
"""Experiment (December 2026, 'hand stage'): does a two-stage classifier leave chance where the
person-crop classifiers did not ('Findings' in training/README.md)?
Stage 1 (locator): person crop (96 px) -> heat map of the gesturing hand (24x24) + 6-class logits +
a 128-d feature. Stage 2 (hand classifier): a square crop around the located hand (side
HAND_SIDE x person box height, 64 px) + the stage-1 feature -> 6-class logits.
Reads the arrays of build_arrays.py. Usage:
  train_proto.py --arrays DIR --out DIR [--loc-epochs 4] [--cls-epochs 6] [--threads 1]"""
import argparse, json, math, os, time
import cv2
import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

GRID, PERSON, HAND = 24, 96, 64
HAND_SIDE = 0.28  # hand crop side / person box height (the hand is 0.08-0.15 x box height)

p = argparse.ArgumentParser()
p.add_argument("--arrays", required=True); p.add_argument("--out", required=True)
p.add_argument("--loc-epochs", type=int, default=4); p.add_argument("--cls-epochs", type=int, default=6)
p.add_argument("--batch", type=int, default=32); p.add_argument("--lr", type=float, default=2e-3)
p.add_argument("--threads", type=int, default=1); p.add_argument("--jitter", type=float, default=0.12)
p.add_argument("--limit", type=int, default=0); p.add_argument("--seed", type=int, default=0)
p.add_argument("--val-split", default="val")
args = p.parse_args()
torch.set_num_threads(args.threads); cv2.setNumThreads(1)
torch.manual_seed(args.seed)
os.makedirs(args.out, exist_ok=True)
log = open(os.path.join(args.out, "run.log"), "a")
def say(*a):
    s = " ".join(str(x) for x in a); print(s, flush=True); log.write(s + "\n"); log.flush()

def load(split):
    meta = json.load(open(os.path.join(args.arrays, f"{split}.json")))
    px = np.load(os.path.join(args.arrays, f"{split}.npy"), mmap_mode="r")
    recs = meta["records"]
    if args.limit and split == "train":
        recs, px = recs[:args.limit], px[:args.limit]
    return np.asarray(px), recs, meta["size"]
tr_px, tr, S = load("train"); va_px, va, _ = load(args.val_split)
say(f"train {len(tr)} val {len(va)} store {S}px")

def norm(u8):  # N,H,W,3 uint8 BGR -> N,3,H,W float in [-1, 1] (the sidecar normalisation)
    return torch.from_numpy(np.ascontiguousarray(u8)).permute(0, 3, 1, 2).float().div(127.5).sub(1.0)

def person_inputs(px):
    return np.stack([cv2.resize(im, (PERSON, PERSON), interpolation=cv2.INTER_AREA) for im in px])

def hand_uv(r):  # hand centre in store pixels (None for NONE)
    if r["hand"] is None:
        return None
    x0, y0, w, h = r["rect"]
    return ((r["hand"][0] - x0) / w * S, (r["hand"][1] - y0) / h * S)

def hand_crop(im, r, u, v, scale=1.0, flip=False):
    """Square hand crop (in frame pixels) centred at store (u, v), side HAND_SIDE x box height."""
    x0, y0, w, h = r["rect"]
    side = HAND_SIDE * r["box"][3] * scale
    sx, sy = side / w * S, side / h * S  # the square in store pixels (the store stretches the crop)
    if flip:
        im = im[:, ::-1]; u = S - u
    m = np.array([[HAND / sx, 0, HAND / 2 - u * HAND / sx], [0, HAND / sy, HAND / 2 - v * HAND / sy]], np.float32)
    flag = cv2.INTER_AREA if sx > HAND else cv2.INTER_LINEAR
    return cv2.warpAffine(np.ascontiguousarray(im), m, (HAND, HAND), flags=flag, borderMode=cv2.BORDER_REPLICATE)

def block(cin, cout, stride):
    return nn.Sequential(nn.Conv2d(cin, cout, 3, stride, 1, bias=False), nn.BatchNorm2d(cout), nn.ReLU(inplace=True))

class Locator(nn.Module):
    def __init__(self):
        super().__init__()
        self.stem = nn.Sequential(block(3, 32, 2), block(32, 32, 1), block(32, 64, 2), block(64, 64, 1), block(64, 64, 1))
        self.heat = nn.Conv2d(64, 1, 1)
        self.deep = nn.Sequential(block(64, 96, 2), block(96, 96, 1), block(96, 128, 2), block(128, 128, 1))
        self.cls = nn.Linear(128, 6)
    def forward(self, x):
        f = self.stem(x)                       # 64 x 24 x 24
        heat = self.heat(f).flatten(1)         # 576 logits
        feat = self.deep(f).mean((2, 3))       # 128
        return heat, self.cls(feat), feat

class HandNet(nn.Module):
    def __init__(self):
        super().__init__()
        self.trunk = nn.Sequential(block(3, 32, 1), block(32, 32, 2), block(32, 64, 1), block(64, 64, 2),
                                   block(64, 128, 1), block(128, 128, 2), block(128, 128, 2))
        self.head = nn.Sequential(nn.Linear(256, 128), nn.ReLU(inplace=True), nn.Dropout(0.2), nn.Linear(128, 6))
    def forward(self, hand, person_feat):
        return self.head(torch.cat([self.trunk(hand).mean((2, 3)), person_feat], 1))

tr_person, va_person = person_inputs(tr_px), person_inputs(va_px)
tr_y = torch.tensor([r["label"] for r in tr]); va_y = torch.tensor([r["label"] for r in va])

def heat_target(recs, idx, flips):
    t = torch.zeros(len(idx), GRID * GRID); has = torch.zeros(len(idx), dtype=torch.bool)
    ys, xs = torch.meshgrid(torch.arange(GRID) + 0.5, torch.arange(GRID) + 0.5, indexing="ij")
    for k, i in enumerate(idx):
        uv = hand_uv(recs[i])
        if uv is None:
            continue
        u, v = uv[0] / S * GRID, uv[1] / S * GRID
        if not (0 <= u <= GRID and 0 <= v <= GRID):
            continue  # the hand lies outside the crop (an arm cut by the frame edge): no target
        if flips[k]:
            u = GRID - u
        g = torch.exp(-((xs - u) ** 2 + (ys - v) ** 2) / (2 * 0.8 ** 2)).flatten()
        t[k] = g / g.sum(); has[k] = True
    return t, has

def schedule(opt, total):
    return torch.optim.lr_scheduler.OneCycleLR(opt, args.lr, total_steps=total, pct_start=0.1)

def photometric(x, rng):
    g = torch.from_numpy(rng.uniform(0.8, 1.2, (x.shape[0], 1, 1, 1))).float()
    o = torch.from_numpy(rng.uniform(-0.2, 0.2, (x.shape[0], 1, 1, 1))).float()
    return (x * g + o).clamp(-1, 1)

# ---- stage 1
loc = Locator()
steps = args.loc_epochs * (len(tr) // args.batch)
opt = torch.optim.AdamW(loc.parameters(), args.lr, weight_decay=1e-4); sch = schedule(opt, steps)
rng = np.random.default_rng(args.seed); t0 = time.time(); step = 0
for ep in range(args.loc_epochs):
    loc.train(); order = rng.permutation(len(tr))
    for b in range(len(tr) // args.batch):
        idx = order[b * args.batch:(b + 1) * args.batch]
        flips = rng.random(len(idx)) < 0.5
        imgs = np.stack([tr_person[i][:, ::-1] if f else tr_person[i] for i, f in zip(idx, flips)])
        x = photometric(norm(imgs), rng)
        tgt, has = heat_target(tr, idx, flips)
        heat, logits, _ = loc(x)
        lh = -(tgt[has] * F.log_softmax(heat[has], 1)).sum(1).mean() if has.any() else heat.sum() * 0
        lc = F.cross_entropy(logits, tr_y[idx])
        loss = lh + lc
        opt.zero_grad(); loss.backward(); opt.step(); sch.step(); step += 1
        if step % 100 == 0:
            say(f"loc step {step}/{steps} heat {lh.item():.3f} cls {lc.item():.3f} {time.time() - t0:.0f} s")

@torch.no_grad()
def run_locator(person):
    loc.eval(); heats, logits, feats = [], [], []
    for b in range(0, len(person), 256):
        h, l, f = loc(norm(person[b:b + 256])); heats.append(h); logits.append(l); feats.append(f)
    h = torch.cat(heats).view(-1, GRID, GRID)
    k = h.flatten(1).argmax(1)
    v, u = (k // GRID).float() + 0.5, (k % GRID).float() + 0.5
    return torch.stack([u, v], 1).numpy() / GRID * S, torch.cat(logits), torch.cat(feats)

tr_uv, _, tr_feat = run_locator(tr_person)
va_uv, va_logits, va_feat = run_locator(va_person)
err = [math.hypot(va_uv[i][0] - hand_uv(r)[0], va_uv[i][1] - hand_uv(r)[1]) / S for i, r in enumerate(va) if r["hand"]]
say(f"locator val: hand error / crop side median {np.median(err):.3f} p90 {np.percentile(err, 90):.3f}; "
    f"within 0.05: {np.mean(np.array(err) < 0.05):.3f}; person-crop class acc {(va_logits.argmax(1) == va_y).float().mean():.3f}")
torch.save(loc.state_dict(), os.path.join(args.out, "locator.pt"))

# ---- stage 2 (stage-1 feature frozen: computed once, unflipped; flipping the hand crop alone keeps the label)
net = HandNet()
steps = args.cls_epochs * (len(tr) // args.batch)
opt = torch.optim.AdamW(net.parameters(), args.lr, weight_decay=1e-4); sch = schedule(opt, steps)
def hand_batch(px, recs, uvs, idx, train):
    out = []
    for i in idx:
        r = recs[i]
        gt = hand_uv(r)
        u, v = gt if (train and gt is not None and rng.random() < 0.5) else uvs[i]
        scale, flip = 1.0, False
        if train:
            side_store = HAND_SIDE * r["box"][3] / r["rect"][3] * S
            u += rng.normal(0, args.jitter) * side_store; v += rng.normal(0, args.jitter) * side_store
            scale = math.exp(rng.uniform(-0.15, 0.15)); flip = rng.random() < 0.5
        out.append(hand_crop(px[i], r, u, v, scale, flip))
    return np.stack(out)

def evaluate():
    net.eval(); pred = []
    with torch.no_grad():
        for b in range(0, len(va), 256):
            idx = range(b, min(len(va), b + 256))
            pred.append(net(norm(hand_batch(va_px, va, va_uv, idx, False)), va_feat[list(idx)]).argmax(1))
    return torch.cat(pred)
t0 = time.time(); step = 0
for ep in range(args.cls_epochs):
    net.train(); order = rng.permutation(len(tr))
    for b in range(len(tr) // args.batch):
        idx = order[b * args.batch:(b + 1) * args.batch]
        x = photometric(norm(hand_batch(tr_px, tr, tr_uv, idx, True)), rng)
        loss = F.cross_entropy(net(x, tr_feat[idx]), tr_y[idx])
        opt.zero_grad(); loss.backward(); opt.step(); sch.step(); step += 1
        if step % 100 == 0:
            say(f"cls step {step}/{steps} loss {loss.item():.3f} {time.time() - t0:.0f} s")
    pred = evaluate()
    acc = (pred == va_y).float().mean().item()
    bins = [(2, 5), (5, 10), (10, 15), (15, 20), (20, 25), (25, 28.01)]
    per = []
    for lo, hi in bins:
        m = torch.tensor([lo <= r["distance"] < hi for r in va])
        per.append(f"{lo}-{int(hi)} {(pred[m] == va_y[m]).float().mean().item():.3f}")
    cm = np.zeros((6, 6), int)
    for t_, p_ in zip(va_y.tolist(), pred.tolist()):
        cm[t_, p_] += 1
    say(f"epoch {ep} val acc {acc:.4f} | " + " ".join(per) + f" | {time.time() - t0:.0f} s")
    say("confusion (rows true none pointing thumbs_down thumbs_up stop beckoning):\n" + str(cm))
    torch.save(net.state_dict(), os.path.join(args.out, "handnet.pt"))
