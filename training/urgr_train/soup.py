"""Weight averaging of hand nets that were fine-tuned from one starting point (a "model soup",
Wortsman et al. 2022): the mean of the weights, not of the outputs, so the result costs what one net
costs at run time.

Before averaging, each net's BatchNorms are folded into the convolutions before them (the eval-mode
function written as conv weight x scale plus a bias carried by an identity BatchNorm, the form
onnx_import gives an exported model). Averaging the raw BatchNorm parameters would not average the
functions: two nets can hold the same function with different running statistics, and an imported
model (identity BatchNorms) next to a fine-tuned one (measured statistics) is exactly that case.

Averaging only makes sense for nets that share an initialisation (fine-tunes of one model);
averaging nets trained apart from scratch gives a net that computes neither. `soup_locator.py`
checks the result on the validation split for that reason."""
import torch

from .hand_models import batchnorm_after


@torch.no_grad()
def fold_batchnorm(net):
    """Rewrites `net` in place so that each conv -> BatchNorm pair computes the same eval-mode function
    with the scale in the conv and the BatchNorm an identity (mean 0, variance 1 - eps, gain 1) that
    adds the bias. Returns `net`. Training mode (batch statistics) is not preserved, as with any fold."""
    for conv, bn in batchnorm_after(net).items():
        if conv.bias is not None:
            raise ValueError("fold_batchnorm: a conv with its own bias before a BatchNorm is not a conv_bn_relu block")
        scale = bn.weight.double() / torch.sqrt(bn.running_var.double() + bn.eps)
        conv.weight.copy_((conv.weight.double() * scale.view(-1, 1, 1, 1)).float())
        bias = bn.bias.double() - bn.running_mean.double() * scale
        bn.weight.fill_(1.0)
        bn.bias.copy_(bias.float())
        bn.running_mean.zero_()
        bn.running_var.fill_(1.0 - bn.eps)
    return net


def average_state(nets):
    """The element-wise mean of the folded state dicts of `nets` (modified in place by the fold), in the
    first net's dtypes. Integer buffers (BatchNorm batch counts) are taken from the first net."""
    if not nets:
        raise ValueError("average_state: no nets")
    states = [fold_batchnorm(net).state_dict() for net in nets]
    keys = list(states[0])
    for i, state in enumerate(states[1:], 1):
        if list(state) != keys or any(state[k].shape != states[0][k].shape for k in keys):
            raise ValueError(f"average_state: net {i} has other parameters than net 0 (another architecture)")
    out = {}
    for k in keys:
        if states[0][k].is_floating_point():
            out[k] = (sum(s[k].double() for s in states) / len(states)).to(states[0][k].dtype)
        else:
            out[k] = states[0][k].clone()
    return out
