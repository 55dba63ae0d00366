"""count_flops: the analytic forward FLOPs of one training step's model pass, for model FLOP utilisation."""

from __future__ import annotations

from advdex_common.errors import InputError
from advdex_common.jaas import JAAS_DIM
from advdex_policy.config import PolicyConfig
from advdex_policy.dit import FREQ_DIM


def _linear(rows: int, fan_in: int, fan_out: int) -> int:
    return 2 * rows * fan_in * fan_out


def _block(tokens: int, dim: int, mlp_ratio: float) -> int:
    """qkv, Q K^T, attention x V, output projection and the two MLP matmuls of one transformer block."""
    hidden = int(dim * mlp_ratio)
    attention = 2 * (2 * tokens * tokens * dim)
    return _linear(tokens, dim, 4 * dim) + attention + 2 * _linear(tokens, dim, hidden)


def _image_tokens(config: PolicyConfig) -> tuple[int, int]:
    """(image tokens, their FLOPs per window): the ViT's patches, or the cnn's keypoints (its convolutions at
    strides 2, 2, 1, 1, the 1 x 1 readout, the spatial softmax's expectation and the coordinates' Linear)."""
    d, size = config.vit_dim, config.image_size
    if config.backbone == "cnn":
        flops, side = 0, size
        for c_in, c_out, stride in ((3, 32, 2), (32, 64, 2), (64, 64, 1), (64, 128, 1)):
            side = (side - 1) // stride + 1
            flops += _linear(side * side, 9 * c_in, c_out)
        k = config.keypoints
        flops += _linear(side * side, 128, k) + _linear(k, side * side, 2) + _linear(k, 2, d)
        return k, flops
    p = config.patch_size
    patches = (size // p) ** 2
    return patches, _linear(patches, 3 * p * p, d) + config.vit_depth * _block(patches, d, config.mlp_ratio)


def count_flops(config: PolicyConfig, batch: int) -> int:
    """Forward FLOPs of ``losses()`` on ``batch`` windows: 2 m n k per matmul (convolution and attention
    included), nothing for elementwise ops or the frozen, cached sentence encoder. Forward plus backward is
    about 3x this. The tiny backbone only: an hf backbone's cost depends on the model and the prompt."""
    if config.hf_dir:
        raise InputError("count_flops counts the tiny backbone only; profile an hf backbone instead")
    d, h = config.vit_dim, config.horizon
    tokens_in, image = _image_tokens(config)
    backbone = image + _linear(1, config.text_dim, d) + config.fuse_depth * _block(tokens_in + 2, d, config.mlp_ratio)
    e, state = config.dit_dim, 2 * JAAS_DIM
    tokens = h + 2 if config.action_head == "causal" else h
    head = _linear(h, state, e) + _linear(1, state, e) + _linear(1, e, e) + _linear(1, d, e)
    head += _linear(1, FREQ_DIM, e) + _linear(1, e, e)
    head += config.dit_depth * (_block(tokens, e, config.mlp_ratio) + _linear(1, e, 6 * e))
    head += _linear(1, e, 2 * e) + _linear(h, e, JAAS_DIM)
    k = config.disc_hidden
    discriminator = _linear(1, d + state, k) + _linear(1, k, k) + _linear(1, k, config.n_domains)
    return batch * (backbone + head + discriminator)
