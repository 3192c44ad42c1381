#!/usr/bin/python3
"""Optimisation probe: how fast does each classifier fit a fixed set of 512 unaugmented training crops
(all distances)? Prints train accuracy on that set every 50 steps. Usage: fit_probe.py MODEL LR DROPOUT STEPS [key=value ...]"""
import sys, time, torch, torch.nn.functional as F, numpy as np
sys.path.insert(0, "/work/main/training")
from urgr_train.dataset import GestureDataset
from urgr_train.models import build_classifier, DEFAULT_GVIT
from urgr_train.engine import configure_cpu
configure_cpu(1)
torch.manual_seed(0)
name, lr, dropout, steps = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4])
extra = dict(kv.split("=") for kv in sys.argv[5:])
ds = GestureDataset("/work/data/work", "train", 96, augment=False, cache_dir="/work/data/work/cache")
idx = np.random.default_rng(0).choice(len(ds), 512, replace=False)
X = torch.stack([ds[int(i)]["image"] for i in idx]); Y = torch.tensor([ds[int(i)]["label"] for i in idx])
cfg = dict(DEFAULT_GVIT) if name in ("gvit", "vit") else {"image_size": 96}
cfg.update(dropout=dropout, num_classes=6, **{k: (float(v) if "." in v else int(v)) for k, v in extra.items()})
net = build_classifier(name, **cfg)
opt = torch.optim.AdamW(net.parameters(), lr=lr, weight_decay=0.0787)
g = torch.Generator().manual_seed(0); t0 = time.time()
for s in range(1, steps + 1):
    b = torch.randint(0, 512, (32,), generator=g)
    for grp in opt.param_groups: grp["lr"] = lr * min(1.0, s / 50)
    loss = F.cross_entropy(net(X[b]), Y[b]); opt.zero_grad(); loss.backward()
    torch.nn.utils.clip_grad_norm_(net.parameters(), 1.0); opt.step()
    if s % 50 == 0:
        net.eval()
        with torch.no_grad(): acc = (net(X).argmax(1) == Y).float().mean().item()
        net.train(); print(f"{name} lr={lr} do={dropout} {extra} step {s} loss {loss.item():.3f} fit-acc {acc:.3f} {time.time()-t0:.0f}s", flush=True)
