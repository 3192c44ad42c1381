"""urgr training package: HQ-Net and GViT (URGR paper, sections 3.3-3.4), their baselines,
the paper's degradation and crop rule, the dataset reader and the training engine."""

GESTURES = ["none", "pointing", "thumbs_down", "thumbs_up", "stop", "beckoning"]
