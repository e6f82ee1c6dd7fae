"""Whisper's text decoder in torch, to score given texts against one clip (teacher forcing).

CTranslate2 runs the encoder and the free beam search fast, but it cannot tell how likely a
*given* sentence is (its `align` recomputes the cross-attention keys for every candidate).
Rescoring command candidates ("pick up the glue stick" vs "... blue stick")
needs exactly that, for tens of candidates per clip, so the decoder is re-implemented here
over the same weights, read from the CTranslate2 `model.bin` (WhisperSpec, float16/float32):
the cross-attention keys and values of a clip are computed once, the shared prompt once, and
every candidate then costs only its own few tokens.

Scores are sums of natural-log probabilities over the full vocabulary (so the end-of-text
token can be scored too: a candidate that stops early is penalised where the audio goes on).
The big matrix products run in bfloat16 where the CPU has bf16 units (AMX / AVX512-BF16),
the rest in float32.
"""

from __future__ import annotations

import functools
import struct
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from graspdiagram.errors import ModelFileError

# torch is imported inside the functions that run the network (deferred): it costs seconds, and
# asr.py imports this module for its encoder choice even when only CTranslate2 runs.

_DTYPES = {0: np.float32, 1: np.int8, 2: np.int16, 3: np.int32, 4: np.float16}
_GELU, _GELU_TANH = 3, 1  # ctranslate2.specs.common_spec.Activation


def read_ct2_variables(path: Path, prefix: str = "decoder/") -> dict[str, np.ndarray]:
    """The variables of a CTranslate2 model.bin whose names start with `prefix` (binary v6)."""
    data = memoryview(Path(path).read_bytes())
    offset = 0

    def take(fmt: str):
        nonlocal offset
        values = struct.unpack_from(fmt, data, offset)
        offset += struct.calcsize(fmt)
        return values

    def string() -> str:
        nonlocal offset
        (n,) = take("<H")
        text = bytes(data[offset: offset + n - 1]).decode("utf-8")
        offset += n
        return text

    try:
        (version,) = take("<I")
        if version not in (5, 6):
            raise ValueError(f"binary version {version}")
        spec = string()
        if spec != "WhisperSpec":
            raise ValueError(f"a {spec}, not a Whisper model")
        take("<I")  # spec revision
        (count,) = take("<I")
        out: dict[str, np.ndarray] = {}
        for _ in range(count):
            name = string()
            (rank,) = take("<B")
            dims = take("<" + "I" * rank) if rank else ()
            (dtype,) = take("<B")
            (size,) = take("<I")
            if name.startswith(prefix):
                if dtype not in _DTYPES:
                    raise ValueError(f"variable {name} has data type {dtype} (quantized weights)")
                out[name[len(prefix):]] = np.frombuffer(data[offset: offset + size], _DTYPES[dtype]).reshape(dims)
            offset += size
        (aliases,) = take("<I")
        for _ in range(aliases):
            alias, target = string(), string()
            if alias.startswith(prefix) and target.startswith(prefix):
                out[alias[len(prefix):]] = out[target[len(prefix):]]
    except (struct.error, ValueError, UnicodeDecodeError) as err:
        raise ModelFileError(f"cannot read the Whisper decoder weights in {path} ({err})",
                             "pass a CTranslate2 Whisper model folder saved in float16 or float32 "
                             "(ct2-transformers-converter --quantization float16)") from err
    return out


def linear_weights(weights: dict[str, np.ndarray], name: str, dtype=None) -> tuple:
    """(weight, bias) torch tensors of a linear or conv layer, float32 unless `dtype` says."""
    import torch

    def tensor(key: str):
        t = torch.from_numpy(np.asarray(weights[key], np.float32).copy())
        return t if dtype is None else t.to(dtype)

    return tensor(name + "/weight"), tensor(name + "/bias")


def norm_weights(weights: dict[str, np.ndarray], name: str) -> tuple:
    """(gamma, beta) float32 torch tensors of a layer norm."""
    import torch

    return tuple(torch.from_numpy(np.asarray(weights[f"{name}/{k}"], np.float32).copy()) for k in ("gamma", "beta"))


def block_weights(weights: dict[str, np.ndarray], dtype=None) -> list[dict]:
    """Per transformer layer, its self-attention and feed-forward weights (what Whisper's
    encoder and decoder layers share); linear layers in `dtype`, norms in float32."""
    layers, k = [], 0
    while f"layer_{k}/self_attention/linear_0/weight" in weights:
        p = f"layer_{k}/"
        layers.append({
            "sa_norm": norm_weights(weights, p + "self_attention/layer_norm"),
            "sa_qkv": linear_weights(weights, p + "self_attention/linear_0", dtype),
            "sa_out": linear_weights(weights, p + "self_attention/linear_1", dtype),
            "ff_norm": norm_weights(weights, p + "ffn/layer_norm"),
            "ff_in": linear_weights(weights, p + "ffn/linear_0", dtype),
            "ff_out": linear_weights(weights, p + "ffn/linear_1", dtype),
        })
        k += 1
    return layers


@dataclass
class ClipState:
    """A clip and a text prefix: cross-attention keys/values per layer (of the clip), the
    self-attention keys/values of the prefix, and the distribution of the next token."""

    cross: list  # per layer (K, V): (1, heads, frames, head_dim)
    prompt_kv: list  # per layer (K, V): (1, heads, P, head_dim)
    prompt_length: int
    last_logprobs: object  # log-probabilities of the token after the prefix, (vocab,)
    prefix_score: float = 0.0  # log P(prefix tokens after the first prompt | audio, prompt)


@functools.lru_cache(maxsize=1)
def _cpu_flags() -> str:
    try:
        return Path("/proc/cpuinfo").read_text()
    except OSError:
        return ""


def bf16_is_fast() -> bool:
    """True where the CPU multiplies bfloat16 natively (AMX or AVX512-BF16)."""
    flags = _cpu_flags()
    return " amx_bf16" in flags or " avx512_bf16" in flags


def int8_is_fast() -> bool:
    """True where the CPU has int8 dot-product instructions (VNNI, AMX), which CTranslate2's
    int8 matrix products need to beat float32."""
    flags = _cpu_flags()
    return any(f in flags for f in (" avx512_vnni", " avx_vnni", " amx_int8"))


class WhisperTextDecoder:
    """Float32 torch decoder; thread-safe for scoring (one lock around the forward passes)."""

    def __init__(self, model_dir: str | Path, threads: int = 2, bf16: bool | None = None):
        import torch

        self.model_dir = Path(model_dir)
        weights = read_ct2_variables(self.model_dir / "model.bin")
        try:
            self.heads = int(weights["num_heads"].reshape(-1)[0])
            activation = int(weights["activation"].reshape(-1)[0]) if "activation" in weights else _GELU
            pre_norm = bool(weights["pre_norm"].reshape(-1)[0]) if "pre_norm" in weights else True
            if activation not in (_GELU, _GELU_TANH) or not pre_norm:
                raise KeyError(f"activation {activation}, pre_norm {pre_norm}")
            self._approximate = "tanh" if activation == _GELU_TANH else "none"
            t = lambda name: torch.from_numpy(np.asarray(weights[name], np.float32).copy())  # noqa: E731
            self.embedding = t("embeddings/weight")
            self.positions = t("position_encodings/encodings")
            self.final_norm = norm_weights(weights, "layer_norm")
            self.layers = block_weights(weights)
            for k, layer in enumerate(self.layers):  # and the cross-attention on the audio
                p = f"layer_{k}/attention/"
                layer.update(ca_norm=norm_weights(weights, p + "layer_norm"),
                             ca_q=linear_weights(weights, p + "linear_0"),
                             ca_kv=linear_weights(weights, p + "linear_1"),
                             ca_out=linear_weights(weights, p + "linear_2"))
        except KeyError as err:
            raise ModelFileError(f"{self.model_dir / 'model.bin'} is not a Whisper decoder this code knows ({err})",
                                 "pass a CTranslate2 Whisper model converted from openai/whisper-*") from err
        if not self.layers:
            raise ModelFileError(f"{self.model_dir / 'model.bin'} holds no decoder layers",
                                 "pass a CTranslate2 Whisper model folder")
        self.dim = int(self.embedding.shape[1])
        self.head_dim = self.dim // self.heads
        self.threads = threads
        self.bf16 = bf16_is_fast() if bf16 is None else bf16
        if self.bf16:  # the large products: vocabulary projection, cross keys/values, FFN
            self._embedding_mm = self.embedding.to(torch.bfloat16)
            for layer in self.layers:
                for key in ("ca_kv", "ff_in", "ff_out"):
                    w, b = layer[key]
                    layer[key] = (w.to(torch.bfloat16), b.to(torch.bfloat16))
        else:
            self._embedding_mm = self.embedding
        self._lock = threading.Lock()

    # ---- building blocks ---------------------------------------------------------------------

    def _norm(self, x, gb):
        import torch.nn.functional as F

        return F.layer_norm(x, (self.dim,), gb[0], gb[1], eps=1e-5)

    def _split(self, x):  # (B, T, D) -> (B, H, T, hd)
        b, n, _ = x.shape
        return x.view(b, n, self.heads, self.head_dim).transpose(1, 2)

    def _linear(self, x, wb):
        import torch.nn.functional as F

        w, b = wb
        if w.dtype != x.dtype:
            return F.linear(x.to(w.dtype), w, b).float()
        return F.linear(x, w, b)

    def _layers(self, x, cross, past, mask):
        """Runs the decoder layers on x (B, T, D) (positions already added); returns x and the new
        self-attention keys/values per layer (B, H, T, hd)."""
        import torch
        import torch.nn.functional as F

        new_kv = []
        for layer, (ck, cv), kv in zip(self.layers, cross, past):
            h = self._norm(x, layer["sa_norm"])
            q, k, v = F.linear(h, *layer["sa_qkv"]).split(self.dim, dim=-1)
            q, k, v = self._split(q), self._split(k), self._split(v)
            new_kv.append((k, v))
            if kv is not None:
                pk, pv = kv
                k = torch.cat([pk.expand(k.shape[0], -1, -1, -1), k], dim=2)
                v = torch.cat([pv.expand(v.shape[0], -1, -1, -1), v], dim=2)
            a = F.scaled_dot_product_attention(q, k, v, attn_mask=mask)
            x = x + F.linear(a.transpose(1, 2).reshape(x.shape), *layer["sa_out"])
            h = self._norm(x, layer["ca_norm"])
            # Every candidate attends to the same clip: one attention over all their queries.
            b, n, _ = x.shape
            q = F.linear(h, *layer["ca_q"]).reshape(1, b * n, self.heads, self.head_dim).transpose(1, 2)
            a = F.scaled_dot_product_attention(q.to(ck.dtype), ck, cv).float()  # (1, H, b*n, hd)
            x = x + F.linear(a.transpose(1, 2).reshape(b, n, self.dim), *layer["ca_out"])
            h = self._norm(x, layer["ff_norm"])
            x = x + self._linear(F.gelu(self._linear(h, layer["ff_in"]), approximate=self._approximate),
                                 layer["ff_out"])
        return x, new_kv

    def _logits(self, x):
        h = self._norm(x, self.final_norm)
        return (h.to(self._embedding_mm.dtype) @ self._embedding_mm.T).float()

    def _logprobs(self, x):
        import torch

        return torch.log_softmax(self._logits(x), dim=-1)

    # ---- public --------------------------------------------------------------------------------

    def prepare(self, encoder_output: np.ndarray, prompt: Sequence[int]) -> ClipState:
        """Cross keys/values of a clip (encoder output (1, frames, D)) and the prompt's state."""
        import torch
        import torch.nn.functional as F

        with self._lock, torch.inference_mode():
            self._threads()
            enc = torch.from_numpy(np.ascontiguousarray(encoder_output, np.float32)).reshape(1, -1, self.dim)
            cross = []
            for layer in self.layers:
                w, b = layer["ca_kv"]
                k, v = F.linear(enc.to(w.dtype), w, b).split(self.dim, dim=-1)
                cross.append((self._split(k).contiguous(), self._split(v).contiguous()))
            ids = torch.tensor([list(prompt)], dtype=torch.long)
            n = ids.shape[1]
            x = self.embedding[ids] + self.positions[:n]
            causal = torch.ones(n, n, dtype=torch.bool).tril()
            x, kv = self._layers(x, cross, [None] * len(self.layers), causal)
            last = self._logprobs(x[:, -1])[0]
        return ClipState(cross=cross, prompt_kv=kv, prompt_length=n, last_logprobs=last)

    def extend(self, state: ClipState, tokens: Sequence[int]) -> ClipState:
        """The state after `tokens` more of prefix, with their log-probability added."""
        return self.extend_many(state, [tokens])[0]

    def extend_many(self, state: ClipState, prefixes: Sequence[Sequence[int]]) -> list[ClipState]:
        """extend() for several prefixes in one pass. One pass matters: the vocabulary
        projection streams the whole (vocabulary x width) matrix from memory whatever the
        number of rows, so a few rows cost nearly as much as many."""
        import torch

        prefixes = [list(t) for t in prefixes]
        todo = [i for i, t in enumerate(prefixes) if t]
        out = [state] * len(prefixes)
        if not todo:
            return out
        with self._lock, torch.inference_mode():
            self._threads()
            p, length = state.prompt_length, max(len(prefixes[i]) for i in todo)
            ids = torch.tensor([prefixes[i] + [0] * (length - len(prefixes[i])) for i in todo], dtype=torch.long)
            x = self.embedding[ids] + self.positions[p: p + length]
            mask = torch.ones(length, p + length, dtype=torch.bool)
            mask[:, p:] = torch.ones(length, length, dtype=torch.bool).tril()  # padding comes last: unseen
            x, kv = self._layers(x, state.cross, state.prompt_kv, mask)
            valid = torch.tensor([[k < len(prefixes[i]) for k in range(length)] for i in todo])
            logprobs = self._logprobs(x[valid])  # the real tokens' rows, prefix after prefix
            row = 0
            for b, i in enumerate(todo):
                tokens, n = prefixes[i], len(prefixes[i])
                mine, row = logprobs[row: row + n], row + n
                gained = float(state.last_logprobs[tokens[0]])
                if n > 1:
                    gained += float(mine[torch.arange(n - 1), torch.tensor(tokens[1:])].sum())
                merged = [(torch.cat([pk, k[b:b + 1, :, :n]], dim=2), torch.cat([pv, v[b:b + 1, :, :n]], dim=2))
                          for (pk, pv), (k, v) in zip(state.prompt_kv, kv)]
                out[i] = ClipState(cross=state.cross, prompt_kv=merged, prompt_length=p + n,
                                   last_logprobs=mine[-1], prefix_score=state.prefix_score + gained)
        return out

    def score(self, state: ClipState, candidates: Sequence[Sequence[int]], batch: int = 64) -> np.ndarray:
        """log P(candidate tokens | audio, prompt) for each candidate (token lists after the prompt)."""
        import torch

        out = np.zeros(len(candidates), np.float64)
        order = sorted(range(len(candidates)), key=lambda i: len(candidates[i]))
        with self._lock, torch.inference_mode():
            self._threads()
            for s in range(0, len(order), batch):
                chunk = [list(candidates[i]) for i in order[s: s + batch]]
                length = max(len(c) for c in chunk)
                if length == 0:
                    continue
                ids = torch.tensor([c + [0] * (length - len(c)) for c in chunk], dtype=torch.long)
                p = state.prompt_length
                if p + length > self.positions.shape[0]:
                    raise ValueError(f"prompt + candidate ({p + length} tokens) exceed the decoder's context")
                x = self.embedding[ids] + self.positions[p: p + length]
                mask = torch.ones(length, p + length, dtype=torch.bool)
                mask[:, p:] = torch.ones(length, length, dtype=torch.bool).tril()
                x, _ = self._layers(x, state.cross, state.prompt_kv, mask)
                first = state.last_logprobs[ids[:, 0]]
                rest = torch.zeros(len(chunk))
                if length > 1:  # log-probability of each next token: its logit less the log-sum-exp
                    # only at real positions: the vocabulary projection is most of the cost
                    valid = torch.tensor([[k + 1 < len(c) for k in range(length - 1)] for c in chunk])
                    logits = self._logits(x[:, :-1][valid])
                    targets = ids[:, 1:][valid]
                    picked = logits.gather(-1, targets[:, None])[:, 0] - torch.logsumexp(logits, dim=-1)
                    rest.index_add_(0, valid.nonzero()[:, 0], picked)
                for row, i in enumerate(order[s: s + batch]):
                    out[i] = float(first[row] + rest[row])
        return out

    def _threads(self) -> None:
        import torch

        if torch.get_num_threads() > self.threads:
            torch.set_num_threads(self.threads)
