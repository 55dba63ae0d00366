"""The backbone E_theta: (images (B, H, W, 3) uint8, instructions) -> cognition token z_t (B, out_dim).

``tiny``: a ViT over the image trained from scratch, the instruction's frozen sentence embedding, and a few
transformer layers over [cognition, instruction, image tokens]; z_t = the cognition token's output.
``cnn``: the same fusion over keypoint tokens instead of patches: a small convolutional network and a spatial
softmax (diffusion_policy's and robomimic's visual encoder for few demonstrations) give K image keypoints, the
expected (x, y) of K learned feature maps, each a token.
``hf:<dir>``: a Hugging Face vision-language model from a local directory; a learned cognition embedding is
appended after each prompt and z_t = the model's last hidden state there.
"""

from __future__ import annotations

from pathlib import Path

import torch
import torch.nn.functional as F
from torch import nn

from advdex_common.errors import InputError
from advdex_policy.config import PolicyConfig
from advdex_policy.layers import Block, xavier_init
from advdex_policy.text import SentenceEncoder, quiet_transformers


def check_images(images: torch.Tensor) -> None:
    if not isinstance(images, torch.Tensor) or images.dtype != torch.uint8 or images.ndim != 4 or images.shape[-1] != 3:
        got = f"{tuple(images.shape)} {images.dtype}" if isinstance(images, torch.Tensor) else type(images).__name__
        raise InputError(f"images must be a (B, H, W, 3) uint8 tensor, got {got}")


class TinyBackbone(nn.Module):
    """``tiny`` (a ViT) or, with ``keypoints``, ``cnn`` (spatial-softmax keypoints) image tokens, fused with the
    instruction and a learned cognition token."""

    def __init__(self, config: PolicyConfig, keypoints: bool = False):
        super().__init__()
        d, p = config.vit_dim, config.patch_size
        self.image_size = config.image_size
        self.out_dim = d
        if keypoints:
            self.keypoints = KeypointTokens(d, config.keypoints)
        else:  # the ViT's parts keep their checkpoint names (backbone.patch_embed, ...)
            self.keypoints = None
            self.patch_embed = nn.Conv2d(3, d, p, stride=p)
            self.pos_embed = nn.Parameter(torch.zeros(1, (config.image_size // p) ** 2, d))
            self.vit = nn.ModuleList(Block(d, config.vit_heads, config.mlp_ratio) for _ in range(config.vit_depth))
        self.text = SentenceEncoder(config.text_model, config.text_dim)
        self.text_proj = nn.Linear(config.text_dim, d)
        self.cognition = nn.Parameter(torch.zeros(1, 1, d))
        self.fuse = nn.ModuleList(Block(d, config.vit_heads, config.mlp_ratio) for _ in range(config.fuse_depth))
        self.norm = nn.LayerNorm(d, eps=1e-6)
        xavier_init(self)
        if keypoints:
            self.keypoints.initialize()
        else:
            nn.init.xavier_uniform_(self.patch_embed.weight.view(d, -1))
            nn.init.zeros_(self.patch_embed.bias)
            nn.init.normal_(self.pos_embed, std=0.02)
        nn.init.normal_(self.cognition, std=0.02)

    def traceable_parts(self) -> list[nn.Module]:
        """The parts torch.compile can trace: all but the sentence encoder (its tokenizer is Python)."""
        image = [self.keypoints] if self.keypoints is not None else [self.patch_embed, *self.vit]
        return [*image, self.text_proj, *self.fuse, self.norm]

    def patches(self, x: torch.Tensor) -> torch.Tensor:
        """The ViT's tokens of (B, 3, S, S) images: (B, (S / patch)^2, D)."""
        x = self.patch_embed(x).flatten(2).transpose(1, 2) + self.pos_embed
        for block in self.vit:
            x = block(x)
        return x

    def forward(self, images: torch.Tensor, instructions: list[str]) -> torch.Tensor:
        check_images(images)
        x = images.permute(0, 3, 1, 2).float() / 127.5 - 1  # (B, 3, H, W) in [-1, 1]
        if x.shape[-2:] != (self.image_size, self.image_size):
            x = F.interpolate(x, size=(self.image_size,) * 2, mode="bilinear", antialias=True, align_corners=False)
        x = self.keypoints(x) if self.keypoints is not None else self.patches(x)  # (B, N, D)
        text = self.text_proj(self.text.encode(list(instructions)).to(x.device))  # (B, D)
        x = torch.cat([self.cognition.expand(len(x), -1, -1), text[:, None], x], dim=1)  # (B, 2 + N, D)
        for block in self.fuse:
            x = block(x)
        return self.norm(x[:, 0])


class GroupNorm32(nn.GroupNorm):
    """GroupNorm computed in fp32 under autocast, its output in the input's dtype (guided-diffusion's GroupNorm32):
    the statistics keep their precision, and torch's CPU GroupNorm was 8x slower in bf16 than in fp32."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return super().forward(x.float()).type(x.dtype)


def conv_block(c_in: int, c_out: int, stride: int) -> nn.Sequential:
    """3 x 3 convolution, GroupNorm (batch-independent, as diffusion_policy swaps BatchNorm for it), ReLU."""
    return nn.Sequential(nn.Conv2d(c_in, c_out, 3, stride, 1), GroupNorm32(8, c_out), nn.ReLU())


class KeypointTokens(nn.Module):
    """(B, 3, S, S) -> (B, K, D): a 4-layer CNN (stride 4 in all), K feature maps, and their spatial softmax's
    expected (x, y) in [-1, 1] (Levine et al. 2016; robomimic's SpatialSoftmax), each keypoint a token: a
    Linear of its coordinates plus a learned embedding of which keypoint it is."""

    def __init__(self, d: int, k: int):
        super().__init__()
        self.cnn = nn.Sequential(
            conv_block(3, 32, 2),
            conv_block(32, 64, 2),
            conv_block(64, 64, 1),
            conv_block(64, 128, 1),
            nn.Conv2d(128, k, 1),
        )
        self.temperature = nn.Parameter(torch.zeros(()))  # log of the softmax's inverse temperature
        self.coords = nn.Linear(2, d)
        self.which = nn.Parameter(torch.zeros(1, k, d))

    def initialize(self) -> None:
        """After the owner's Xavier init: Kaiming convolutions for the ReLUs, N(0, 0.02) keypoint embeddings."""
        for m in self.cnn.modules():
            if isinstance(m, nn.Conv2d):
                nn.init.kaiming_normal_(m.weight, nonlinearity="relu")
                nn.init.zeros_(m.bias)
        nn.init.normal_(self.which, std=0.02)

    def coordinates(self, x: torch.Tensor) -> torch.Tensor:
        """(B, K, 2): each feature map's softmax-weighted mean (x, y), in [-1, 1] from the left / top edge."""
        maps = self.cnn(x)  # (B, K, h, w)
        h, w = maps.shape[-2:]
        attention = (maps.flatten(2) * self.temperature.exp()).softmax(-1)  # (B, K, h w)
        ys, xs = torch.meshgrid(
            torch.linspace(-1, 1, h, device=x.device), torch.linspace(-1, 1, w, device=x.device), indexing="ij"
        )
        return attention @ torch.stack([xs.flatten(), ys.flatten()], -1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.coords(self.coordinates(x)) + self.which  # (B, K, D)


class HFBackbone(nn.Module):
    """Any transformers vision-language model whose processor takes ``images`` + ``text`` with an image token
    and whose base model (``AutoModel``) returns ``last_hidden_state`` (PaliGemma, LLaVA, Idefics3, ...).
    ``pretrained=False`` builds the architecture from the directory's config only (the checkpoint's weights
    follow)."""

    def __init__(self, directory: str, pretrained: bool = True):
        super().__init__()
        from transformers import AutoConfig, AutoModel, AutoProcessor

        if not Path(directory).is_dir():
            raise InputError(f"hf backbone {directory}: no such directory (a local Hugging Face model is expected)")
        try:
            with quiet_transformers():
                self.processor = AutoProcessor.from_pretrained(directory, local_files_only=True)
                if pretrained:
                    self.vlm = AutoModel.from_pretrained(directory, local_files_only=True)
                else:
                    self.vlm = AutoModel.from_config(AutoConfig.from_pretrained(directory, local_files_only=True))
        except (OSError, ValueError) as err:  # transformers' "not a model directory" errors
            raise InputError(f"hf backbone {directory}: cannot load a processor and model ({err})") from None
        self.processor.tokenizer.padding_side = "right"
        self.out_dim = self.vlm.config.get_text_config().hidden_size
        self.cognition = nn.Parameter(torch.randn(self.out_dim) * 0.02)
        self._slots: torch.Tensor | None = None
        self.vlm.get_input_embeddings().register_forward_hook(self._insert_cognition)

    def _insert_cognition(self, module: nn.Module, args: tuple, embeds: torch.Tensor) -> torch.Tensor:
        return torch.where(self._slots[..., None], self.cognition.to(embeds.dtype), embeds)

    def forward(self, images: torch.Tensor, instructions: list[str]) -> torch.Tensor:
        check_images(images)
        token = self.processor.image_token
        prompts = [s if token in s else token + s for s in instructions]
        inputs = self.processor(images=list(images.cpu().numpy()), text=prompts, return_tensors="pt", padding="longest")
        inputs.pop("labels", None)
        lengths = inputs["attention_mask"].sum(1)  # right padding: the cognition slot follows the prompt
        for key, fill in (("input_ids", self.processor.tokenizer.pad_token_id or 0), ("attention_mask", 0)):
            inputs[key] = F.pad(inputs[key], (0, 1), value=fill)
        if "token_type_ids" in inputs:
            inputs["token_type_ids"] = F.pad(inputs["token_type_ids"], (0, 1), value=0)  # part of the prefix
        slots = F.one_hot(lengths, inputs["input_ids"].shape[1]).bool()
        inputs["attention_mask"] = inputs["attention_mask"] | slots
        device, dtype = self.cognition.device, next(self.vlm.parameters()).dtype
        inputs = {k: v.to(device, dtype) if v.is_floating_point() else v.to(device) for k, v in inputs.items()}
        self._slots = slots.to(device)
        try:
            hidden = self.vlm(**inputs).last_hidden_state
        finally:
            self._slots = None
        return hidden[torch.arange(len(hidden), device=device), lengths.to(device)].float()


def build_backbone(config: PolicyConfig, pretrained: bool = True) -> nn.Module:
    if config.hf_dir:
        return HFBackbone(config.hf_dir, pretrained)
    return TinyBackbone(config, keypoints=config.backbone == "cnn")
