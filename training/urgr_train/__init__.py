"""urgr training package: HQ-Net and GViT (URGR paper, sections 3.3-3.4), their baselines,
the paper's degradation and crop rule, the dataset reader and the training engine."""

import cv2

# Data loading runs in forked DataLoader workers. OpenCV's TBB thread pool must not start in the
# parent first: a TBB scheduler copied by fork can deadlock the worker that inherits it.
cv2.setNumThreads(1)

from .gestures import GESTURES  # noqa: E402,F401  (id order, from include/urgr/common/gestures.def)
