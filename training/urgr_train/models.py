"""HQ-Net, GViT and the ablation baselines, written so that OpenCV 4.6 DNN runs the ONNX export
exactly (see shared/MODEL-RUNTIME.md):
- bicubic resizing is two MatMuls with fixed interpolation matrices (OpenCV has no cubic Resize);
- attention scales q BEFORE q @ k^T (OpenCV's fusion silently drops a scalar after a MatMul);
- LayerNorm weight/bias are applied with their full static [1, N, C] shape;
- the class token is expanded to a batch read as a Python int (a constant 1 at export);
- every reshape uses Python ints or -1, never a traced shape; no nn.MultiheadAttention.
All sizes are fixed at construction (static shapes), so a model is built for one input size.
"""
import math

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F
import torchvision

from . import GESTURES

CLASSIFIER_NAMES = ("gvit", "gcn", "vit", "densenet", "cnn")
# The defaults of the training scripts, chosen for the 2-core budget (training/MODEL_CHOICES.md).
DEFAULT_GVIT = {"image_size": 96, "gcn_channels": [16, 32], "patch": 12, "dim": 64, "depth": 3, "heads": 2,
                "mlp_ratio": 2.0, "dropout": 0.4, "vit_dropout": 0.1, "pool": "cls"}
DEFAULT_HQNET = {"image_size": 96, "width": 8, "edge_width": 8, "latent": [16, 32, 64], "attn_heads": 2,
                 "dropout": 0.4}


# ---------------------------------------------------------------------------------------------
# Fixed-matrix bicubic resize
# ---------------------------------------------------------------------------------------------
def _cubic_weight(t, a=-0.75):
    t = abs(t)
    if t <= 1.0:
        return ((a + 2.0) * t - (a + 3.0)) * t * t + 1.0
    if t < 2.0:
        return (((t - 5.0) * t + 8.0) * t - 4.0) * a
    return 0.0


def bicubic_matrix(n_in, n_out):
    """[n_out, n_in] matrix M with out = M @ in along one axis: Keys cubic (a = -0.75), half-pixel
    centres, replicated borders; the same as F.interpolate(mode='bicubic', align_corners=False)."""
    m = np.zeros((n_out, n_in), dtype=np.float64)
    scale = n_in / n_out
    for o in range(n_out):
        src = (o + 0.5) * scale - 0.5
        base = math.floor(src)
        t = src - base
        for k in range(-1, 3):
            idx = min(max(base + k, 0), n_in - 1)
            m[o, idx] += _cubic_weight(k - t)
    return m


class BicubicResize(nn.Module):
    """Bicubic resize of [B, C, h_in, w_in] to [B, C, h_out, w_out] as x @ Mw^T, then the same along
    H through a transpose, so both MatMuls have a constant second operand."""

    def __init__(self, h_in, w_in, h_out, w_out):
        super().__init__()
        self.register_buffer("mw_t", torch.tensor(bicubic_matrix(w_in, w_out).T, dtype=torch.float32))
        self.register_buffer("mh_t", torch.tensor(bicubic_matrix(h_in, h_out).T, dtype=torch.float32))

    def forward(self, x):
        y = torch.matmul(x, self.mw_t)                     # [B, C, h_in, w_out]
        y = torch.matmul(y.transpose(2, 3), self.mh_t)     # [B, C, w_out, h_out]
        return y.transpose(2, 3)


# ---------------------------------------------------------------------------------------------
# Graph convolution over the 8-neighbour pixel lattice
# ---------------------------------------------------------------------------------------------
def dense_normalised_adjacency(h, w, self_loops=False):
    """The explicit D^-1/2 E D^-1/2 over the h*w pixel graph (row-major node order; E + I with
    self_loops); for tests."""
    n = h * w
    e = torch.zeros(n, n, dtype=torch.float64)
    for y in range(h):
        for x in range(w):
            for dy in (-1, 0, 1):
                for dx in (-1, 0, 1):
                    yy, xx = y + dy, x + dx
                    if (dy or dx or self_loops) and 0 <= yy < h and 0 <= xx < w:
                        e[y * w + x, yy * w + xx] = 1.0
    d_inv_sqrt = e.sum(1).rsqrt()
    return d_inv_sqrt[:, None] * e * d_inv_sqrt[None, :]


class GraphAggregate(nn.Module):
    """D^-1/2 E D^-1/2 H on the pixel lattice, exact at the borders: (A H)_i = s_i sum_j s_j H_j with
    s = deg^-1/2, i.e. scale by s, sum the 8 neighbours (zero padding, so missing neighbours add
    nothing), scale by s again.
    Exported graph: the neighbour sum is a fixed 3x3 all-ones-but-centre depthwise conv, and the
    degree map is computed in the graph from a ones map shaped like the input (the same conv over
    ones counts the neighbours): OpenCV 4.6 cannot multiply by a constant per-pixel map (its Scale
    layer rejects [1,1,H,W] and its conv fusion breaks on [1,C,H,W]), but multiplies two computed
    tensors with channel broadcast exactly.
    Training (eager): the same sum as a 3x3 box sum minus the centre (avg_pool2d, several times
    faster than a grouped conv's backward on CPU) and a cached degree map; equal up to float
    rounding (tests/test_models.py).
    With self_loops the pixel itself is a neighbour too (E + I, degrees 4/6/9): not the paper's graph,
    which leaves a pixel's own value out of its GC layer (docs/EXPERIMENTS.md section 1)."""

    def __init__(self, channels, self_loops=False):
        super().__init__()
        self.channels, self.self_loops = channels, self_loops
        kernel = torch.ones(channels, 1, 3, 3)
        if not self_loops:
            kernel[:, :, 1, 1] = 0.0
        self.register_buffer("kernel", kernel)
        self.register_buffer("degree_kernel", kernel[:1].clone())
        self._inv_sqrt_deg_cache = {}

    def _graph_form(self, x):
        ones = x[:, 0:1] * 0.0 + 1.0
        inv_sqrt_deg = torch.rsqrt(F.conv2d(ones, self.degree_kernel, padding=1))
        x = F.conv2d(x * inv_sqrt_deg, self.kernel, padding=1, groups=self.channels)
        return x * inv_sqrt_deg

    def _inv_sqrt_deg(self, x):
        key = (x.shape[-2], x.shape[-1], x.device, x.dtype)
        if key not in self._inv_sqrt_deg_cache:
            ones = torch.ones(1, 1, key[0], key[1], device=x.device, dtype=x.dtype)
            self._inv_sqrt_deg_cache[key] = torch.rsqrt(F.conv2d(ones, self.degree_kernel.to(x.dtype), padding=1))
        return self._inv_sqrt_deg_cache[key]

    def _eager_form(self, x):
        s = self._inv_sqrt_deg(x)
        y = x * s
        neighbours = F.avg_pool2d(y, 3, stride=1, padding=1, count_include_pad=True) * 9.0
        if not self.self_loops:
            neighbours = neighbours - y
        return neighbours * s

    exported_form = False  # set by exported_form(): PyTorch references computed as the graph does

    def forward(self, x):
        if GraphAggregate.exported_form or torch.onnx.is_in_onnx_export() or torch.jit.is_tracing():
            return self._graph_form(x)
        return self._eager_form(x)


class exported_form:
    """Context in which every GraphAggregate computes exactly the exported graph's ops (for the
    reference outputs that parity fixtures store)."""

    def __enter__(self):
        self.saved = GraphAggregate.exported_form
        GraphAggregate.exported_form = True

    def __exit__(self, *exc):
        GraphAggregate.exported_form = self.saved


class GraphConv(nn.Module):
    """One GC layer of the paper: sigma(D^-1/2 E D^-1/2 H W) with sigma = GLU over channels
    (W is a 1x1 conv to 2*c_out channels, GLU halves them)."""

    def __init__(self, c_in, c_out, self_loops=False):
        super().__init__()
        self.aggregate = GraphAggregate(c_in, self_loops)
        self.weight = nn.Conv2d(c_in, 2 * c_out, 1)

    def forward(self, x):
        return F.glu(self.weight(self.aggregate(x)), dim=1)


# ---------------------------------------------------------------------------------------------
# Transformer parts
# ---------------------------------------------------------------------------------------------
class StaticLayerNorm(nn.Module):
    """LayerNorm over the last axis of [B, N, C] whose affine weight/bias are applied with the full
    static shape [1, N, C] (OpenCV 4.6 fails on the 1-D weight Mul of nn.LayerNorm)."""

    def __init__(self, n_tokens, dim, eps=1e-6):
        super().__init__()
        self.n_tokens, self.dim, self.eps = n_tokens, dim, eps
        self.weight = nn.Parameter(torch.ones(dim))
        self.bias = nn.Parameter(torch.zeros(dim))

    def forward(self, x):
        x = F.layer_norm(x, (self.dim,), None, None, self.eps)
        shape = (1, self.n_tokens, self.dim)
        return x * self.weight.view(1, 1, self.dim).expand(*shape) + self.bias.view(1, 1, self.dim).expand(*shape)


class SelfAttention(nn.Module):
    """Multi-head self-attention written by hand; q is scaled before q @ k^T. Keeps the last
    attention map when `record` is set (the export checks it is not near-uniform)."""

    def __init__(self, n_tokens, dim, heads, attn_dropout=0.0):
        super().__init__()
        if dim % heads:
            raise ValueError(f"attention dim {dim} is not divisible by heads {heads}")
        self.n_tokens, self.dim, self.heads = n_tokens, dim, heads
        self.head_dim = dim // heads
        self.scale = self.head_dim ** -0.5
        self.qkv = nn.Linear(dim, 3 * dim)
        self.proj = nn.Linear(dim, dim)
        self.attn_dropout = nn.Dropout(attn_dropout)
        self.record = False
        self.last_attention = None

    def _heads(self, t):
        return t.reshape(-1, self.n_tokens, self.heads, self.head_dim).permute(0, 2, 1, 3)

    def forward(self, x):
        qkv = self.qkv(x)
        d = self.dim
        q = self._heads(qkv[:, :, 0:d]) * self.scale
        k = self._heads(qkv[:, :, d:2 * d])
        v = self._heads(qkv[:, :, 2 * d:3 * d])
        attn = torch.softmax(torch.matmul(q, k.transpose(2, 3)), dim=-1)
        if self.record:
            self.last_attention = attn.detach()
        out = torch.matmul(self.attn_dropout(attn), v)
        out = out.permute(0, 2, 1, 3).reshape(-1, self.n_tokens, d)
        return self.proj(out)


class TransformerBlock(nn.Module):
    def __init__(self, n_tokens, dim, heads, mlp_ratio, dropout, attn_dropout=0.0):
        super().__init__()
        self.norm1 = StaticLayerNorm(n_tokens, dim)
        self.attn = SelfAttention(n_tokens, dim, heads, attn_dropout)
        self.norm2 = StaticLayerNorm(n_tokens, dim)
        hidden = int(dim * mlp_ratio)
        self.mlp = nn.Sequential(nn.Linear(dim, hidden), nn.GELU(), nn.Dropout(dropout),
                                 nn.Linear(hidden, dim), nn.Dropout(dropout))

    def forward(self, x):
        x = x + self.attn(self.norm1(x))
        return x + self.mlp(self.norm2(x))


class ViTEncoder(nn.Module):
    """Transformer encoder over a [B, dim, gh, gw] embedding map (the GCN output in GViT, a patch
    conv in the ViT-only baseline) + classification head. pool='cls' reads a class token,
    pool='mean' averages the tokens (the paper's 'global average pooling' head). num_classes 0: no
    head; encode() gives the normalised tokens to a caller with heads of its own."""

    def __init__(self, grid_h, grid_w, dim, depth, heads, mlp_ratio, dropout, num_classes, pool):
        super().__init__()
        if pool not in ("cls", "mean"):
            raise ValueError(f"pool must be 'cls' or 'mean', got {pool!r}")
        self.pool, self.dim = pool, dim
        self.n_patches = grid_h * grid_w
        n_tokens = self.n_patches + (1 if pool == "cls" else 0)
        self.cls_token = nn.Parameter(torch.zeros(1, 1, dim)) if pool == "cls" else None
        self.pos_embed = nn.Parameter(torch.randn(1, n_tokens, dim) * 0.02)
        self.dropout = nn.Dropout(dropout)
        self.blocks = nn.ModuleList(TransformerBlock(n_tokens, dim, heads, mlp_ratio, dropout)
                                    for _ in range(depth))
        self.norm = StaticLayerNorm(n_tokens, dim)
        self.head = nn.Linear(dim, num_classes) if num_classes else None

    def attention_modules(self):
        return [b.attn for b in self.blocks]

    def encode(self, feature_map):
        """[B, dim, gh, gw] -> the normalised tokens [B, N (+1 with the class token first), dim]."""
        tokens = feature_map.reshape(-1, self.dim, self.n_patches).transpose(1, 2)
        if self.cls_token is not None:
            batch = int(tokens.shape[0])  # a Python int: a constant 1 in the exported graph
            tokens = torch.cat([self.cls_token.expand(batch, 1, self.dim), tokens], dim=1)
        x = self.dropout(tokens + self.pos_embed)
        for block in self.blocks:
            x = block(x)
        return self.norm(x)

    def forward(self, feature_map):
        x = self.encode(feature_map)
        pooled = x[:, 0] if self.cls_token is not None else x.mean(dim=1)
        return self.head(pooled)


# ---------------------------------------------------------------------------------------------
# Classifiers: GViT and its baselines
# ---------------------------------------------------------------------------------------------
class GViT(nn.Module):
    """Graph-Vision Transformer: two GC layers (GLU, dropout between them), one conv that cuts the
    channels to the ViT width (kernel = stride = patch, so it also sets the token grid), a ViT whose
    embedding is that map (no flatten projection), a classification head. Outputs logits; softmax
    is applied by the consumer (the sidecar says 'class_logits')."""

    def __init__(self, image_size=96, in_channels=3, gcn_channels=(16, 32), patch=8, dim=64,
                 depth=3, heads=4, mlp_ratio=2.0, dropout=0.4, vit_dropout=0.1, pool="cls",
                 num_classes=len(GESTURES), gcn_self_loops=False):
        super().__init__()
        if image_size % patch:
            raise ValueError(f"image_size {image_size} is not a multiple of patch {patch}")
        c1, c2 = gcn_channels
        self.gc1 = GraphConv(in_channels, c1, gcn_self_loops)
        self.gc_dropout = nn.Dropout(dropout)
        self.gc2 = GraphConv(c1, c2, gcn_self_loops)
        self.to_vit = nn.Conv2d(c2, dim, kernel_size=patch, stride=patch)
        grid = image_size // patch
        self.vit = ViTEncoder(grid, grid, dim, depth, heads, mlp_ratio, vit_dropout, num_classes, pool)

    def attention_modules(self):
        return self.vit.attention_modules()

    def forward(self, x):
        x = self.gc2(self.gc_dropout(self.gc1(x)))
        return self.vit(self.to_vit(x))


class ViTClassifier(nn.Module):
    """ViT-only baseline: the standard patch embedding (a conv, kernel = stride = patch) + the same
    encoder as GViT."""

    def __init__(self, image_size=96, in_channels=3, patch=8, dim=64, depth=3, heads=4,
                 mlp_ratio=2.0, vit_dropout=0.1, pool="cls", num_classes=len(GESTURES), **_ignored):
        super().__init__()
        self.embed = nn.Conv2d(in_channels, dim, kernel_size=patch, stride=patch)
        grid = image_size // patch
        self.vit = ViTEncoder(grid, grid, dim, depth, heads, mlp_ratio, vit_dropout, num_classes, pool)

    def attention_modules(self):
        return self.vit.attention_modules()

    def forward(self, x):
        return self.vit(self.embed(x))


class GCNClassifier(nn.Module):
    """GCN-only baseline: GC layers on a coarsening lattice (2x2 average pooling between stages,
    so the receptive field grows), global average pooling and a linear head."""

    def __init__(self, image_size=96, in_channels=3, gcn_stage_channels=(16, 32, 64, 64),
                 dropout=0.4, num_classes=len(GESTURES), **_ignored):
        super().__init__()
        layers, c_in = [], in_channels
        for i, c_out in enumerate(gcn_stage_channels):
            if i:
                layers += [nn.AvgPool2d(2), nn.Dropout(dropout)]
            layers.append(GraphConv(c_in, c_out))
            c_in = c_out
        self.features = nn.Sequential(*layers)
        self.head = nn.Linear(c_in, num_classes)

    def forward(self, x):
        return self.head(self.features(x).mean(dim=(2, 3)))


class SmallCNN(nn.Module):
    """The paper's 'standard CNN': five conv + max-pool blocks, then fully connected layers."""

    def __init__(self, in_channels=3, cnn_channels=(16, 32, 64, 64, 128), dropout=0.4,
                 num_classes=len(GESTURES), **_ignored):
        super().__init__()
        layers, c_in = [], in_channels
        for c_out in cnn_channels:
            layers += [nn.Conv2d(c_in, c_out, 3, padding=1), nn.BatchNorm2d(c_out), nn.ReLU(inplace=True),
                       nn.MaxPool2d(2)]
            c_in = c_out
        self.features = nn.Sequential(*layers)
        self.head = nn.Sequential(nn.Linear(c_in, 128), nn.ReLU(inplace=True), nn.Dropout(dropout),
                                  nn.Linear(128, 64), nn.ReLU(inplace=True), nn.Linear(64, num_classes))

    def forward(self, x):
        return self.head(self.features(x).mean(dim=(2, 3)))


def build_densenet(growth_rate=12, block_config=(4, 8, 12, 8), num_init_features=32, dropout=0.0,
                   num_classes=len(GESTURES), **_ignored):
    """torchvision DenseNet trained from scratch (the paper's DenseNet-201 'NT' row), narrowed."""
    return torchvision.models.DenseNet(growth_rate=growth_rate, block_config=tuple(block_config),
                                       num_init_features=num_init_features, drop_rate=dropout,
                                       num_classes=num_classes)


# ---------------------------------------------------------------------------------------------
# HQ-Net
# ---------------------------------------------------------------------------------------------
def conv_bn_selu(c_in, c_out, stride=1):
    return nn.Sequential(nn.Conv2d(c_in, c_out, 3, stride=stride, padding=1, bias=False),
                         nn.BatchNorm2d(c_out), nn.SELU(inplace=True))


class HQLayer(nn.Module):
    """The paper's HQ layer: branch A = convs + BN + SELU at full resolution; branch B = one conv
    (stride 2, a cheap low-frequency view) + bicubic resize back to full resolution; A * B,
    fused by a final conv."""

    def __init__(self, c_in, c_out, h, w):
        super().__init__()
        if h % 2 or w % 2:
            raise ValueError(f"HQ layer needs an even size, got {h}x{w}")
        self.branch_a = nn.Sequential(conv_bn_selu(c_in, c_out), conv_bn_selu(c_out, c_out))
        self.branch_b_conv = nn.Conv2d(c_in, c_out, 3, stride=2, padding=1)
        self.branch_b_resize = BicubicResize(h // 2, w // 2, h, w)
        self.fuse = nn.Conv2d(c_out, c_out, 3, padding=1)

    def forward(self, x):
        return self.fuse(self.branch_a(x) * self.branch_b_resize(self.branch_b_conv(x)))


class MapSelfAttention(nn.Module):
    """Self-attention over the positions of a [B, C, h, w] map (pre-norm, residual)."""

    def __init__(self, channels, h, w, heads):
        super().__init__()
        self.channels, self.n = channels, h * w
        self.h, self.w = h, w
        self.norm = StaticLayerNorm(self.n, channels)
        self.attn = SelfAttention(self.n, channels, heads)

    def forward(self, x):
        tokens = x.reshape(-1, self.channels, self.n).transpose(1, 2)
        tokens = tokens + self.attn(self.norm(tokens))
        return tokens.transpose(1, 2).reshape(-1, self.channels, self.h, self.w)


class HQNet(nn.Module):
    """HQ-Net: three paths over the crop, all ending at 1/8 resolution -
    (1) Canny edges -> HQ layer -> strided convs -> latent_edge channels (paper: 284),
    (2) image -> HQ layer -> strided convs -> self-attention -> latent_attn channels (paper: 552),
    (3) conv auto-encoder encoder -> latent_ae channels (paper: 2048), its features kept as skips;
    concatenated (paper: 2884) and expanded by transposed convs with the encoder skips into a
    residual added to the input. Inputs: 'input' [1,3,S,S] normalised image, 'edges' [1,1,S,S] in
    {0,1}; output 'restored' [1,3,S,S] in the input's normalisation."""

    def __init__(self, image_size=96, width=16, edge_width=8, latent=(16, 32, 128), attn_heads=2,
                 dropout=0.0):
        super().__init__()
        if image_size % 8:
            raise ValueError(f"HQ-Net image_size {image_size} is not a multiple of 8")
        s, c, ce = image_size, width, edge_width
        lat_edge, lat_attn, lat_ae = latent
        self.edge_path = nn.Sequential(
            HQLayer(1, ce, s, s), conv_bn_selu(ce, ce, 2), conv_bn_selu(ce, 2 * ce, 2),
            conv_bn_selu(2 * ce, lat_edge, 2))
        self.attn_path = nn.Sequential(
            HQLayer(3, c, s, s), conv_bn_selu(c, c, 2), conv_bn_selu(c, 2 * c, 2),
            conv_bn_selu(2 * c, lat_attn, 2), MapSelfAttention(lat_attn, s // 8, s // 8, attn_heads))
        self.enc1 = conv_bn_selu(3, c)
        self.enc2 = conv_bn_selu(c, 2 * c, 2)
        self.enc3 = conv_bn_selu(2 * c, 4 * c, 2)
        self.enc4 = conv_bn_selu(4 * c, lat_ae, 2)
        total = lat_edge + lat_attn + lat_ae
        self.dropout = nn.Dropout2d(dropout)
        self.bottleneck = conv_bn_selu(total, 4 * c)
        self.up3 = nn.ConvTranspose2d(4 * c, 4 * c, 2, stride=2)
        self.dec3 = conv_bn_selu(8 * c, 2 * c)
        self.up2 = nn.ConvTranspose2d(2 * c, 2 * c, 2, stride=2)
        self.dec2 = conv_bn_selu(4 * c, c)
        self.up1 = nn.ConvTranspose2d(c, c, 2, stride=2)
        self.dec1 = conv_bn_selu(2 * c, c)
        self.out = nn.Conv2d(c, 3, 3, padding=1)
        # Start as the identity (zero residual): training begins at the unrestored input's error
        # instead of a random image's.
        nn.init.zeros_(self.out.weight)
        nn.init.zeros_(self.out.bias)

    def attention_modules(self):
        return [self.attn_path[-1].attn]

    def forward(self, image, edges):
        return self.restore(image, edges)[0]

    def restore(self, image, edges):
        """(restored image, attention-path latent); the latent is a second output of the exported
        graph so that parity tests see the attention directly, not damped by the decoder."""
        e1 = self.enc1(image)
        e2 = self.enc2(e1)
        e3 = self.enc3(e2)
        attention = self.attn_path(image)
        latent = torch.cat([self.edge_path(edges), attention, self.enc4(e3)], dim=1)
        x = self.bottleneck(self.dropout(latent))
        x = self.dec3(torch.cat([self.up3(x), e3], dim=1))
        x = self.dec2(torch.cat([self.up2(x), e2], dim=1))
        x = self.dec1(torch.cat([self.up1(x), e1], dim=1))
        return image + self.out(x), attention


class HQNetWithAttention(nn.Module):
    """HQ-Net as exported: outputs 'restored' and 'attention' (the attention-path latent)."""

    def __init__(self, hqnet):
        super().__init__()
        self.hqnet = hqnet

    def attention_modules(self):
        return self.hqnet.attention_modules()

    def forward(self, image, edges):
        return self.hqnet.restore(image, edges)


# ---------------------------------------------------------------------------------------------
# Factory: models are rebuilt from the config stored in checkpoints
# ---------------------------------------------------------------------------------------------
def build_classifier(name, **config):
    builders = {"gvit": GViT, "vit": ViTClassifier, "gcn": GCNClassifier, "cnn": SmallCNN,
                "densenet": build_densenet}
    if name not in builders:
        raise ValueError(f"unknown classifier {name!r}; choose one of {', '.join(CLASSIFIER_NAMES)}")
    if name == "gvit":
        allowed = {"image_size", "in_channels", "gcn_channels", "patch", "dim", "depth", "heads",
                   "mlp_ratio", "dropout", "vit_dropout", "pool", "num_classes", "gcn_self_loops"}
        config = {k: v for k, v in config.items() if k in allowed}
    return builders[name](**config)


def build_hqnet(**config):
    return HQNet(**config)
