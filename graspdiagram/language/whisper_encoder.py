"""Whisper's audio encoder in torch: bfloat16 where the CPU has bf16 units, else float32.

CTranslate2 runs the encoder in int8 on CPUs (it has no bfloat16 path there). Where the CPU
multiplies bf16 natively (AMX / AVX512-BF16) the same weights run here in torch bfloat16,
faster than CTranslate2's int8 and closer to the float32 model; where the CPU has no int8
dot products (VNNI) either, int8 is slow too and torch float32 runs instead. Which one runs
is WhisperConfig.encoder's choice ("auto").
"""

from __future__ import annotations

import threading
from pathlib import Path

import numpy as np

from graspdiagram.errors import ModelFileError
from graspdiagram.language.whisper_decoder import block_weights, linear_weights, norm_weights, read_ct2_variables

# torch is imported inside the functions that run the network (deferred): see whisper_decoder.py.


class WhisperAudioEncoder:
    """log-mel (80, frames) -> encoder output (1, frames / 2, width), float32 numpy."""

    def __init__(self, model_dir: str | Path, threads: int = 2, bf16: bool = True):
        import torch

        self.model_dir = Path(model_dir)
        weights = read_ct2_variables(self.model_dir / "model.bin", prefix="encoder/")
        self.dtype = torch.bfloat16 if bf16 else torch.float32
        try:
            self.heads = int(weights["num_heads"].reshape(-1)[0])
            self.conv1 = linear_weights(weights, "conv1", self.dtype)
            self.conv2 = linear_weights(weights, "conv2", self.dtype)
            self.positions = torch.from_numpy(np.asarray(weights["position_encodings/encodings"], np.float32).copy())
            self.final_norm = norm_weights(weights, "layer_norm")  # norms stay float32, like the residual stream
            self.layers = block_weights(weights, self.dtype)
        except KeyError as err:
            raise ModelFileError(f"{self.model_dir / 'model.bin'} is not a Whisper encoder this code knows ({err})",
                                 "pass a CTranslate2 Whisper model converted from openai/whisper-*") from err
        if not self.layers:
            raise ModelFileError(f"{self.model_dir / 'model.bin'} holds no encoder layers",
                                 "pass a CTranslate2 Whisper model folder")
        self.dim = int(self.positions.shape[1])
        self.threads = threads
        self._lock = threading.Lock()

    def __call__(self, features: np.ndarray) -> np.ndarray:
        import torch
        import torch.nn.functional as F

        norm = lambda x, gb: F.layer_norm(x, (self.dim,), gb[0], gb[1], eps=1e-5)  # noqa: E731
        with self._lock, torch.inference_mode():
            if torch.get_num_threads() > self.threads:
                torch.set_num_threads(self.threads)
            x = torch.from_numpy(np.ascontiguousarray(features, np.float32)).reshape(1, 80, -1).to(self.dtype)
            x = F.gelu(F.conv1d(x, *self.conv1, padding=1))
            x = F.gelu(F.conv1d(x, *self.conv2, stride=2, padding=1))
            frames = x.shape[-1]
            if frames > self.positions.shape[0]:
                raise ValueError(f"{frames} encoder frames exceed Whisper's 30 s window")
            x = x.transpose(1, 2).float() + self.positions[:frames]  # the residual stream stays float32
            split = lambda z: z.view(1, frames, self.heads, -1).transpose(1, 2)  # noqa: E731
            for layer in self.layers:
                q, k, v = F.linear(norm(x, layer["sa_norm"]).to(self.dtype), *layer["sa_qkv"]).split(self.dim, dim=-1)
                a = F.scaled_dot_product_attention(split(q), split(k), split(v))
                x = x + F.linear(a.transpose(1, 2).reshape(1, frames, self.dim), *layer["sa_out"]).float()
                h = F.gelu(F.linear(norm(x, layer["ff_norm"]).to(self.dtype), *layer["ff_in"]))
                x = x + F.linear(h, *layer["ff_out"]).float()
            return norm(x, self.final_norm).numpy()
