"""The hand stage (training/README.md 'Hand stage'): the nets of the two-stage recogniser, since
classifiers of the whole person crop never found the hand (docs/EXPERIMENTS.md section 1).
- HandLocator: person crop -> `heatmap` (G x G logits over the crop region: where the gesturing hand
  is), `logits` (a 6-class guess from the person crop alone, diagnostic) and `features` (the
  person-level context for the classifier: which arm, where it points).
- HandClassifier: a square crop of the frame around the located hand (`hand`) + the locator's
  `features` (`person_features`) -> the 6 gesture logits.
Plain conv/BN/ReLU, global mean and linear layers only: OpenCV 4.6 DNN runs their ONNX exactly."""
import torch
import torch.nn as nn
import torch.nn.functional as F

from .models import GraphConv, ViTEncoder

DEFAULT_HAND_LOCATOR = {"image_size": 96, "stem_channels": [32, 64], "deep_channels": [96, 128]}
# The paper's GViT as the locator (`arch: gvit`, GViTHandLocator) or the classifier's trunk (`trunk:
# gvit`, GViTTrunk): graph-conv and ViT sizes (GViTFront), the trunk with more graph-conv dropout.
DEFAULT_GVIT_FRONT = {"gcn_channels": [16, 32], "patch": 8, "dim": 96, "depth": 3, "heads": 2, "mlp_ratio": 2.0,
                      "gcn_dropout": 0.1, "vit_dropout": 0.1}
DEFAULT_GVIT_LOCATOR = dict(DEFAULT_GVIT_FRONT, readout="mean")
DEFAULT_GVIT_TRUNK = dict(DEFAULT_GVIT_FRONT, gcn_dropout=0.2)
DEFAULT_HAND_CLASSIFIER = {"image_size": 64, "channels": [32, 64, 128, 128], "features": 128, "hidden": 128,
                           "dropout": 0.2, "aux_head": True, "fusion": "concat", "pool": "mean"}
# How the classifier pools its trunk's cells: mean (the default, and every shipped classifier) | attention.
POOLS = ("mean", "attention")
# How the classifier combines the hand crop with the locator's features:
#   concat: one MLP head on [hand features, locator features];
#   sum:    logits = hand head(hand features) + person head(locator features), each head also trained
#           on its own (train_hand.py), so the hand branch must carry evidence by itself instead of
#           the joint head settling on the locator's features (training/README.md 'Hand stage');
#   late:   logits = hand head(hand features) + person head(locator features) with a single linear
#           hand head: a hand-only net's head (scaled by a weight chosen on val) and the locator's own
#           guess, joined after training by fuse_hand.py; a product of the two experts' softmaxes.
FUSIONS = ("concat", "sum", "late")
# What reads the hand crop: cnn (the default, and every shipped classifier) | gvit (GViTTrunk).
TRUNKS = ("cnn", "gvit")
# Side of the hand crop / person box height: the hand's extent is 0.08-0.15 x the box height
# (5th-95th percentile of the synthetic set), so 0.28 keeps the whole hand in view under locator error.
DEFAULT_HAND_SIDE = 0.28


def conv_bn_relu(c_in, c_out, stride):
    return nn.Sequential(nn.Conv2d(c_in, c_out, 3, stride, 1, bias=False), nn.BatchNorm2d(c_out), nn.ReLU(inplace=True))


def batchnorm_after(net):
    """conv module -> the BatchNorm2d that follows it in a conv_bn_relu block, for every such block of
    `net` (the pairs an ONNX export folds into one Conv)."""
    following = {}
    for block in net.modules():
        if isinstance(block, nn.Sequential):
            children = list(block.children())
            for a, b in zip(children, children[1:]):
                if isinstance(a, nn.Conv2d) and isinstance(b, nn.BatchNorm2d):
                    following[a] = b
    return following


class HandLocator(nn.Module):
    """Two stride-2 stages to the heat-map grid (image_size / 4), two more to the features."""

    def __init__(self, image_size=96, stem_channels=(32, 64), deep_channels=(96, 128), num_classes=6):
        super().__init__()
        if image_size % 16:
            raise ValueError(f"hand locator: image_size must be a multiple of 16, got {image_size}")
        s0, s1 = stem_channels
        d0, d1 = deep_channels
        self.image_size, self.grid, self.feature_size = image_size, image_size // 4, d1
        self.stem = nn.Sequential(conv_bn_relu(3, s0, 2), conv_bn_relu(s0, s0, 1), conv_bn_relu(s0, s1, 2),
                                  conv_bn_relu(s1, s1, 1), conv_bn_relu(s1, s1, 1))
        self.heat = nn.Conv2d(s1, 1, 1)
        self.deep = nn.Sequential(conv_bn_relu(s1, d0, 2), conv_bn_relu(d0, d0, 1), conv_bn_relu(d0, d1, 2),
                                  conv_bn_relu(d1, d1, 1))
        self.cls = nn.Linear(d1, num_classes)

    def forward(self, x):
        f = self.stem(x)
        heatmap = torch.flatten(self.heat(f), 1)
        features = self.deep(f).mean((2, 3))
        return heatmap, self.cls(features), features


class GViTFront(nn.Module):
    """The paper's GViT up to its head, on a square crop: the crop as a pixel graph, two graph-conv
    layers with GLU, one conv (kernel = stride = patch) into the ViT encoder GViT uses (models.ViTEncoder,
    mean-pooled, no head). forward_front(x) -> (the graph-conv features [B, c2, S, S], the normalised
    tokens [B, N, dim]). Its full-resolution graph convs are memory-bound: channels-last weights and
    input train ~2x faster on the CPU (values, state dict and export unchanged); subclasses convert
    once their heads are built."""

    def __init__(self, image_size, gcn_channels, patch, dim, depth, heads, mlp_ratio, gcn_dropout, vit_dropout):
        super().__init__()
        if image_size % patch:
            raise ValueError(f"gvit: image_size {image_size} is not a multiple of patch {patch}")
        c1, c2 = gcn_channels
        self.gc1 = GraphConv(3, c1)
        self.gc_dropout = nn.Dropout(gcn_dropout)
        self.gc2 = GraphConv(c1, c2)
        self.to_vit = nn.Conv2d(c2, dim, kernel_size=patch, stride=patch)
        self.token_grid, self.dim = image_size // patch, dim
        self.vit = ViTEncoder(self.token_grid, self.token_grid, dim, depth, heads, mlp_ratio, vit_dropout, 0, "mean")

    def attention_modules(self):
        return self.vit.attention_modules()

    def forward_front(self, x):
        if not torch.jit.is_tracing() and not torch.onnx.is_in_onnx_export():
            x = x.contiguous(memory_format=torch.channels_last)
        pixels = self.gc2(self.gc_dropout(self.gc1(x)))
        return pixels, self.vit.encode(self.to_vit(pixels))


class GViTTrunk(GViTFront):
    """GViT without its classification head, on the hand crop: [B, 3, S, S] -> [B, dim, 1, 1], the
    mean of the encoder's tokens (the paper's average-pooling head), so it takes the CNN trunk's place
    in front of HandClassifier's heads."""

    def __init__(self, image_size, **sizes):
        super().__init__(image_size, **dict(DEFAULT_GVIT_TRUNK, **sizes))
        self.to(memory_format=torch.channels_last)

    def forward(self, x):
        return self.forward_front(x)[1].mean(dim=1).reshape(-1, self.dim, 1, 1)


class HandClassifier(nn.Module):
    """A small CNN on the hand crop (stride 1 first: the thumb is a few pixels wide), its pooled
    features concatenated with the locator's.
    aux_head: a second head on the hand crop alone, trained beside the main one and not exported.
    Without it the net settled on the locator's features (the person-crop guess, 66% on val) and
    the hand branch added nothing (66.1%, training/README.md 'Hand stage'); the auxiliary loss makes
    the hand branch learn the hand shape on its own."""

    def __init__(self, image_size=64, channels=(32, 64, 128, 128), features=128, hidden=128, dropout=0.2,
                 aux_head=False, num_classes=6, fusion="concat", pool="mean", trunk="cnn", gvit=None):
        super().__init__()
        if trunk not in TRUNKS:
            raise ValueError(f"hand classifier: trunk must be one of {TRUNKS}, got {trunk!r}")
        if pool not in POOLS:
            raise ValueError(f"hand classifier: pool must be one of {POOLS}, got {pool!r}")
        if fusion not in FUSIONS:
            raise ValueError(f"hand classifier: fusion must be one of {FUSIONS}, got {fusion!r}")
        c0, c1, c2, c3 = channels
        self.fusion = fusion
        self.image_size, self.feature_size = image_size, features
        if trunk == "gvit":
            self.trunk = GViTTrunk(image_size, **(gvit or {}))
            c3 = self.trunk.dim  # the heads read the encoder's width
        else:
            self.trunk = nn.Sequential(conv_bn_relu(3, c0, 1), conv_bn_relu(c0, c0, 2), conv_bn_relu(c0, c1, 1),
                                       conv_bn_relu(c1, c1, 2), conv_bn_relu(c1, c2, 1), conv_bn_relu(c2, c2, 2),
                                       conv_bn_relu(c2, c3, 2))
        # attention: a 1x1 conv scores each cell and the trunk's features are averaged with the softmax
        # of those scores as weights, so the hand's cells can outweigh the background around it.
        self.pool_score = nn.Conv2d(c3, 1, 1) if pool == "attention" else None
        if fusion == "concat":
            self.head = nn.Sequential(nn.Linear(c3 + features, hidden), nn.ReLU(inplace=True), nn.Dropout(dropout),
                                      nn.Linear(hidden, num_classes))
            self.hand_head = nn.Linear(c3, num_classes) if aux_head else None
        elif fusion == "late":
            self.hand_head = nn.Linear(c3, num_classes)
            self.person_head = nn.Linear(features, num_classes)
        else:
            self.hand_head = nn.Sequential(nn.Linear(c3, hidden), nn.ReLU(inplace=True), nn.Dropout(dropout),
                                           nn.Linear(hidden, num_classes))
            self.person_head = nn.Linear(features, num_classes)

    def forward(self, hand, person_features, with_aux=False, feature_drop=0.0):
        """Logits (what is exported); with_aux (training): (logits, hand-only logits or None), and
        feature_drop zeroes the whole locator feature vector of that share of the samples, so the
        main head cannot lean on it alone."""
        pooled = self.pool(self.trunk(hand))
        if self.training and feature_drop > 0:
            keep = torch.rand(person_features.shape[0], 1, device=person_features.device) >= feature_drop
            person_features = person_features * keep.to(person_features.dtype)
        if self.fusion in ("sum", "late"):
            hand_logits = self.hand_head(pooled)
            logits = hand_logits + self.person_head(person_features)
            return (logits, hand_logits) if with_aux else logits
        logits = self.head(torch.cat([pooled, person_features], 1))
        if not with_aux:
            return logits
        return logits, (self.hand_head(pooled) if self.hand_head is not None else None)

    def pool(self, cells):
        if self.pool_score is None:
            return cells.mean((2, 3))
        if cells.shape[2] * cells.shape[3] == 1:  # one cell: its weight is 1 (and OpenCV 4.6 cannot run
            return torch.flatten(cells, 1)        # the per-cell scale of a 1 x 1 map)
        scores = self.pool_score(cells)
        weights = torch.softmax(torch.flatten(scores, 1), 1).reshape(scores.shape)  # [B, 1, H, W], sums to 1
        return torch.flatten((cells * weights).sum((2, 3), keepdim=True), 1)

    def init_person_head(self, locator):
        """sum and late fusion: start the person head as the locator's own person-crop guess (the same linear
        map of the same features), so training begins at the locator's accuracy and the hand head
        learns what the person crop does not show."""
        with torch.no_grad():
            self.person_head.weight.copy_(locator.cls.weight)
            self.person_head.bias.copy_(locator.cls.bias)


class GViTHandLocator(GViTFront):
    """The paper's GViT read as a hand locator (the CNN HandLocator's outputs, so the runtime's hand
    stage takes either). Its tokens give the 6-class guess and the features (their mean) and, each
    through a transposed conv to the cells it covers, the heat map over the crop; the graph-conv
    features pooled to the heat-map grid add the local detail of the pixels. The heat-map loss is
    what a GViT of the whole person crop lacked: told where the hand is, the tokens must see it.
    readout heat: the features are the tokens' mean and their mean weighted by the heat map (where the
    net puts the hand; the gradient stops there, so only the heat-map loss moves the map)."""

    def __init__(self, image_size=96, num_classes=6, readout="mean", **sizes):
        sizes = dict(DEFAULT_GVIT_FRONT, **sizes)
        patch, dim = sizes["patch"], sizes["dim"]
        if readout not in ("mean", "heat"):
            raise ValueError(f"gvit hand locator: readout must be 'mean' or 'heat', got {readout!r}")
        if image_size % 16 or image_size % patch or patch % 4:
            raise ValueError(f"gvit hand locator: image_size {image_size} must be a multiple of 16 and of patch "
                             f"{patch}, and patch a multiple of 4 (the heat-map cell)")
        super().__init__(image_size, **sizes)
        self.readout = readout
        self.image_size, self.grid = image_size, image_size // 4
        self.feature_size = dim * (2 if readout == "heat" else 1)
        self.max_batch = 1  # OpenCV 4.6 runs its transformer one image at a time (the sidecar says so)
        self.cells = patch // 4  # heat-map cells per token side
        self.token_heat = nn.ConvTranspose2d(dim, 1, kernel_size=self.cells, stride=self.cells)
        self.pixel_pool = nn.AvgPool2d(4)
        self.pixel_heat = nn.Conv2d(sizes["gcn_channels"][1], 1, 1)
        self.cls = nn.Linear(self.feature_size, num_classes)
        self.to(memory_format=torch.channels_last)

    def forward(self, x):
        pixels, tokens = self.forward_front(x)
        features = tokens.mean(dim=1)
        token_map = tokens.transpose(1, 2).reshape(-1, self.dim, self.token_grid, self.token_grid)
        heat = torch.flatten(self.token_heat(token_map) + self.pixel_heat(self.pixel_pool(pixels)), 1)
        if self.readout == "heat":
            where = torch.softmax(heat.detach(), 1).reshape(-1, 1, self.grid, self.grid)
            share = F.avg_pool2d(where, self.cells) * float(self.cells * self.cells)  # a token's cells, summed
            features = torch.cat([features, (token_map * share).sum((2, 3))], 1)
        return heat, self.cls(features), features


class LocatorEnsemble(nn.Module):
    """Hand locators trained apart, read as one (training/ensemble_locators.py): every member runs on
    the same person crop; `heatmap` = the heat-map logits weighted by `heatmap_weights`, `features` =
    the members' features side by side, `logits` = `cls` of those, which ensemble_locators.py sets to
    the mean of the members' guesses (a geometric mean of their probabilities). The outputs are those
    of one HandLocator, so the runtime, the mirror read and a late-fused classifier (whose person head
    is then this `cls`) read it unchanged; it costs the members' time together."""

    def __init__(self, members, heatmap_weights, num_classes=6):
        super().__init__()
        if len(members) < 2:
            raise ValueError(f"locator ensemble: needs at least two members, got {len(members)}")
        if len(heatmap_weights) != len(members):
            raise ValueError(f"locator ensemble: {len(heatmap_weights)} heatmap_weights for {len(members)} members")
        if not any(heatmap_weights) or any(w < 0 for w in heatmap_weights):
            raise ValueError(f"locator ensemble: heatmap_weights must be >= 0 and not all 0, got {list(heatmap_weights)}")
        sizes = {(m.image_size, m.grid) for m in members}
        if len(sizes) != 1:
            raise ValueError(f"locator ensemble: the members differ in input size or grid: {sorted(sizes)}")
        self.members = nn.ModuleList(members)
        self.heatmap_weights = [float(w) for w in heatmap_weights]
        self.image_size, self.grid = members[0].image_size, members[0].grid
        self.feature_size = sum(m.feature_size for m in members)
        # One member OpenCV runs one image at a time makes the whole graph so (the sidecar says so).
        self.max_batch = 1 if any(getattr(m, "max_batch", 0) == 1 for m in members) else 0
        self.cls = nn.Linear(self.feature_size, num_classes)

    def forward(self, x):
        heatmap, features = None, []
        for weight, member in zip(self.heatmap_weights, self.members):
            f = member.stem(x)
            features.append(member.deep(f).mean((2, 3)))
            if weight:  # a member without weight in the heat map needs no heat-map head in the graph
                heat = torch.flatten(member.heat(f), 1) * weight
                heatmap = heat if heatmap is None else heatmap + heat
        # The last axis, not 1: OpenCV 4.6 gives ReduceMean's output a batch of two as [2, 1, C].
        features = torch.cat(features, -1)
        return heatmap, self.cls(features), features

    def set_mean_guess(self):
        """cls := the mean of the members' own guesses: [W_1 ... W_n] / n, mean bias."""
        with torch.no_grad():
            n = len(self.members)
            self.cls.weight.copy_(torch.cat([m.cls.weight for m in self.members], 1) / n)
            self.cls.bias.copy_(torch.stack([m.cls.bias for m in self.members]).mean(0))


def build_hand_locator(**config):
    if "members" in config:  # an ensemble (LocatorEnsemble): its members' configs and heat-map weights
        members = [build_hand_locator(**member) for member in config["members"]]
        return LocatorEnsemble(members, config.get("heatmap_weights") or [1.0 / len(members)] * len(members))
    if config.get("arch", "cnn") == "gvit":
        return GViTHandLocator(config.get("image_size", DEFAULT_HAND_LOCATOR["image_size"]), **(config.get("gvit") or {}))
    cfg = dict(DEFAULT_HAND_LOCATOR, **config)
    return HandLocator(cfg["image_size"], tuple(cfg["stem_channels"]), tuple(cfg["deep_channels"]))


def build_hand_classifier(**config):
    cfg = dict(DEFAULT_HAND_CLASSIFIER, **config)
    return HandClassifier(cfg["image_size"], tuple(cfg["channels"]), cfg["features"], cfg["hidden"], cfg["dropout"],
                          cfg.get("aux_head", False), fusion=cfg.get("fusion", "concat"), pool=cfg.get("pool", "mean"),
                          trunk=cfg.get("trunk", "cnn"), gvit=cfg.get("gvit"))
