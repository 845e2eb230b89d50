"""The networks (PyTorch). All recurrent parts are unidirectional LSTMs (causal by construction).

- :class:`InitNet` — learnable RNN initialisation (paper sec. 2.2; PIP's ``RNNWithInit``): an FCN
  (2 x 128, ReLU) maps the calibrated initial pose (and, for the VRN, the initial velocity, eq. 1) to
  every layer's initial ``h`` and ``c``. Used only at step 0; trained jointly with its LSTM.
- :class:`RecurrentNet` — MLP -> ``layers``-layer LSTM -> linear head. VRN (MLP 256-128-64, sec. 3.2),
  the region sub-models ("identical architectures to the VRN"), PRN, CFN, VEN.
- :class:`FeatureNet` — the global feature extractor (GFE). The paper names it (Fig. 1) but does not
  define it; here it is a per-frame MLP 72-256-128 with ReLU over all six sensors' normalised data.
  Per frame (not recurrent) because the LSTMs downstream carry the temporal context; stateless, it
  adds one small graph and no state to the runtime.
- :class:`TSN` — trajectory scale network (sec. 2.5): a linear input layer, positional encoding
  (ALiBi, relative), ``layers`` pre-LN Transformer encoder layers with a causal sliding-window
  attention mask, a linear output layer; :class:`TsnStep` is its one-frame-at-a-time form with a
  key/value cache (the exported graph). Written out (not ``nn.TransformerEncoder``) so that the
  exported graph and its mask are exactly what is tested.
- :class:`SimuCap` — runs a configuration's networks over whole sequences in graph order.
"""
from __future__ import annotations

import math
from typing import Dict, List, Tuple

import torch
from torch import nn

from . import layout as L
from .config import Config, NetSpec, TsnSpec


def mlp(sizes: List[int], last_relu: bool = True) -> nn.Sequential:
    mods: List[nn.Module] = []
    for i in range(len(sizes) - 1):
        mods.append(nn.Linear(sizes[i], sizes[i + 1]))
        if i < len(sizes) - 2 or last_relu:
            mods.append(nn.ReLU())
    return nn.Sequential(*mods)


class InitNet(nn.Module):
    """init inputs [B, n] -> (h0, c0), each [layers, B, hidden]."""

    def __init__(self, in_dim: int, hidden: Tuple[int, int], layers: int, lstm_hidden: int):
        super().__init__()
        self.layers, self.lstm_hidden = layers, lstm_hidden
        self.fcn = mlp([in_dim, hidden[0], hidden[1], 2 * layers * lstm_hidden], last_relu=False)

    def forward(self, z: torch.Tensor) -> Tuple[torch.Tensor, torch.Tensor]:
        b = z.shape[0]
        s = self.fcn(z).reshape(b, 2, self.layers, self.lstm_hidden).permute(1, 2, 0, 3)
        return s[0].contiguous(), s[1].contiguous()


def init_dim(name: str) -> int:
    return {"init_pose": L.POSE_DIM, "init_vel": L.VEL_DIM}[name]


class _Assemble(nn.Module):
    """Concatenates a net's named inputs, each optionally a subset of positions (a Gather in ONNX)."""

    def __init__(self, spec: NetSpec, widths: Dict[str, int]):
        super().__init__()
        self.names = [i.name for i in spec.inputs]
        self.dim = 0
        for k, i in enumerate(spec.inputs):
            if i.index is not None:
                if max(i.index) >= widths[i.name]:
                    raise ValueError(f"{spec.name}: index {max(i.index)} out of {i.name}'s width {widths[i.name]}")
                self.register_buffer(f"idx{k}", torch.tensor(i.index, dtype=torch.long), persistent=False)
                self.dim += len(i.index)
            else:
                self.dim += widths[i.name]
        self.has_index = [i.index is not None for i in spec.inputs]

    def forward(self, named: Dict[str, torch.Tensor]) -> torch.Tensor:
        parts = []
        for k, name in enumerate(self.names):
            t = named[name]
            if self.has_index[k]:
                t = torch.index_select(t, -1, getattr(self, f"idx{k}"))
            parts.append(t)
        return torch.cat(parts, dim=-1) if len(parts) > 1 else parts[0]


class FeatureNet(nn.Module):
    def __init__(self, spec: NetSpec, widths: Dict[str, int]):
        super().__init__()
        self.spec = spec
        self.assemble = _Assemble(spec, widths)
        (self.out_name, out_dim), = spec.outputs.items()
        self.net = mlp([self.assemble.dim] + spec.mlp + [out_dim], last_relu=True)

    def forward(self, named: Dict[str, torch.Tensor]) -> Dict[str, torch.Tensor]:
        return {self.out_name: self.net(self.assemble(named))}


class RecurrentNet(nn.Module):
    def __init__(self, spec: NetSpec, widths: Dict[str, int]):
        super().__init__()
        self.spec = spec
        self.assemble = _Assemble(spec, widths)
        self.mlp = mlp([self.assemble.dim] + spec.mlp, last_relu=True)
        self.lstm = nn.LSTM(spec.mlp[-1], spec.hidden, spec.layers, batch_first=True)
        self.head = nn.Linear(spec.hidden, sum(spec.outputs.values()))
        self.init = None
        if spec.init:
            self.init = InitNet(sum(init_dim(n) for n in spec.init), spec.init_hidden, spec.layers, spec.hidden)

    def initial_state(self, named: Dict[str, torch.Tensor], batch: int) -> Tuple[torch.Tensor, torch.Tensor]:
        if self.init is None:
            z = torch.zeros(self.spec.layers, batch, self.spec.hidden)
            return z, z.clone()
        return self.init(torch.cat([named[n] for n in self.spec.init], dim=-1))

    def step_raw(self, named: Dict[str, torch.Tensor], state):
        """Inputs [B, T, ...] (any T) and a state -> raw head output [B, T, out], new state."""
        y, state = self.lstm(self.mlp(self.assemble(named)), state)
        return self.head(y), state

    def split(self, y: torch.Tensor, activate: bool) -> Dict[str, torch.Tensor]:
        out, k = {}, 0
        for name, w in self.spec.outputs.items():
            t = y[..., k : k + w]
            if activate and self.spec.activation.get(name) == "sigmoid":
                t = torch.sigmoid(t)
            out[name] = t
            k += w
        return out


def build_net(spec: NetSpec, widths: Dict[str, int]) -> nn.Module:
    if spec.kind == "mlp":
        return FeatureNet(spec, widths)
    if spec.kind == "rnn":
        return RecurrentNet(spec, widths)
    raise ValueError(f"{spec.name}: unknown kind {spec.kind!r}")


class SimuCap(nn.Module):
    """A configuration's networks (without the TSN), run over sequences in graph order."""

    def __init__(self, cfg: Config):
        super().__init__()
        self.cfg = cfg
        self.widths: Dict[str, int] = {"x": L.INPUT_DIM, "init_pose": L.POSE_DIM, "init_vel": L.VEL_DIM}
        self.nets = nn.ModuleDict()
        for spec in cfg.nets:
            for i in spec.inputs:
                if i.name not in self.widths:
                    raise ValueError(f"{spec.name}: input {i.name!r} is produced by no earlier network")
            self.nets[spec.name] = build_net(spec, self.widths)
            for name, w in spec.outputs.items():
                if name in self.widths:
                    raise ValueError(f"{spec.name}: output name {name!r} already used")
                self.widths[name] = w

    def forward(self, x: torch.Tensor, init_pose: torch.Tensor, init_vel: torch.Tensor):
        """x [B, T, 72], init_pose [B, 90], init_vel [B, 18] -> (outputs, raw): every network output,
        [B, T, width]. ``outputs`` are what the exported graphs return (sigmoid applied to logits) and
        what downstream nets read, as at run time; ``raw`` keeps logits (training uses BCE with logits)."""
        named = {"x": x, "init_pose": init_pose, "init_vel": init_vel}
        raw: Dict[str, torch.Tensor] = {}
        for spec in self.cfg.nets:
            net = self.nets[spec.name]
            if spec.kind == "mlp":
                o = net(named)
                named.update(o)
                raw.update(o)
            else:
                y, _ = net.step_raw(named, net.initial_state(named, x.shape[0]))
                raw.update(net.split(y, activate=False))
                named.update(net.split(y, activate=True))
        outputs = {k: named[k] for k in raw}
        return outputs, raw


# ---------------------------------------------------------------------------------------------
# TSN


#: TSN per-frame features: the old (physics) trajectory's root velocity (3, m/s) and the six sensors'
#: free accelerations / ACC_SCALE (18), all in the world frame (y-up); see
#: :func:`simucap_train.data.tsn_features`.
TSN_FEATURES = 3 + 18


def alibi_slopes(heads: int) -> torch.Tensor:
    """Per-head slopes ``2^(-8 h / H)``, h = 1..H (Press et al. 2022, "Train Short, Test Long", sec. 3)."""
    return torch.tensor([2.0 ** (-8.0 * (h + 1) / heads) for h in range(heads)])


class _EncoderLayer(nn.Module):
    """Pre-LN encoder layer: h + MHA(LN(h)), then h + FFN(LN(h)) (Vaswani et al. 2017, eq. 1 for the
    attention; pre-LN as Xiong et al. 2020)."""

    def __init__(self, d: int, heads: int, ff: int):
        super().__init__()
        if d % heads:
            raise ValueError(f"TSN width {d} is not divisible by {heads} heads")
        self.heads, self.dk = heads, d // heads
        self.ln1, self.ln2 = nn.LayerNorm(d), nn.LayerNorm(d)
        self.qkv = nn.Linear(d, 3 * d)
        self.proj = nn.Linear(d, d)
        self.ff = nn.Sequential(nn.Linear(d, ff), nn.GELU(), nn.Linear(ff, d))

    def forward(self, h: torch.Tensor, bias: torch.Tensor) -> torch.Tensor:
        b, w, d = h.shape
        q, k, v = self.qkv(self.ln1(h)).reshape(b, w, 3, self.heads, self.dk).permute(2, 0, 3, 1, 4)
        att = torch.matmul(q, k.transpose(-1, -2)) * (1.0 / math.sqrt(self.dk)) + bias
        y = torch.matmul(torch.softmax(att, dim=-1), v).transpose(1, 2).reshape(b, w, d)
        h = h + self.proj(y)
        return h + self.ff(self.ln2(h))


class TSN(nn.Module):
    """Trajectory scale network, causal, with sliding-window attention: ``seq [B, T, 21]`` (any T)
    and ``valid [B, T]`` (1 = real frame, 0 = padding) -> the corrected root velocity of every frame
    ``[B, T, 3]`` with ``all_tokens``, else of the newest frame ``[B, 3]`` (m/s, world frame).

    Attention (every layer): query q may attend key k iff ``q - W < k <= q`` and k is valid, or
    ``k == q`` (a padded query keeps one key, so its softmax stays finite; valid queries never see
    padding). ``W = spec.window``. Positions enter only as ALiBi biases ``-slope_h * (q - k)``
    (relative), so a token's keys and values in every layer depend on its own past alone, never on
    where a window starts: this is what makes the run-time form exact and cheap. The exported graph is
    :class:`TsnStep`, one frame per call with a cache of the last ``W - 1`` frames' keys and values
    per layer (KV cache; Beltagy et al. 2020 "Longformer" sec. 3.1 for the sliding window), so a frame
    costs one token's projections instead of a whole window. The receptive field is
    ``layers * (W - 1) + 1`` frames. Training runs whole clips (several windows long) through the same
    banded mask, every token a target. The bias is additive, -1e9 where not allowed (not -inf, which
    gives NaN in fully masked rows).
    """

    def __init__(self, spec: TsnSpec):
        super().__init__()
        self.spec = spec
        self.inp = nn.Linear(TSN_FEATURES, spec.d_model)
        self.layers = nn.ModuleList([_EncoderLayer(spec.d_model, spec.heads, spec.ff) for _ in range(spec.layers)])
        self.ln = nn.LayerNorm(spec.d_model)
        self.out = nn.Linear(spec.d_model, 3)
        self.register_buffer("slopes", alibi_slopes(spec.heads), persistent=False)

    def _bias(self, t: int, valid: torch.Tensor) -> torch.Tensor:
        """[B, heads, T, T] additive attention bias (banded causal mask + ALiBi)."""
        q = torch.arange(t)[:, None]
        k = torch.arange(t)[None, :]
        dist = (q - k).float()
        band = ((k <= q) & (q - k < self.spec.window)).float()
        allowed = band[None] * valid[:, None, :]
        allowed = torch.clamp(allowed + torch.eye(t)[None], max=1.0)
        mask = (allowed - 1.0) * 1e9
        return mask[:, None] - self.slopes[None, :, None, None] * dist[None, None]

    def forward(self, seq: torch.Tensor, valid: torch.Tensor, all_tokens: bool = False) -> torch.Tensor:
        h = self.inp(seq)
        bias = self._bias(seq.shape[1], valid)
        for layer in self.layers:
            h = layer(h, bias)
        y = self.out(self.ln(h))
        return y if all_tokens else y[:, -1]


class TsnStep(nn.Module):
    """The TSN's run-time form: one frame in, with the keys and values of the previous ``W - 1``
    frames per layer, exactly :class:`TSN` (sliding-window attention) one token at a time.

    Inputs: ``x [1, 21]`` (this frame's features), ``kv [layers, 2, heads, C, head_dim]`` (C = W - 1
    cache slots, in ANY order: attention does not care about order, positions enter only through
    ``age``), ``age [C]`` (frames between a slot's frame and this one, >= 1), ``valid [C]`` (1 = slot
    holds a frame). Outputs: ``root_vel [1, 3]`` and ``kv_new [layers, 2, heads, head_dim]``, this
    frame's keys and values, which the caller writes into the slot of the oldest frame (a ring).
    """

    def __init__(self, tsn: TSN):
        super().__init__()
        self.tsn = tsn

    def forward(self, x: torch.Tensor, kv: torch.Tensor, age: torch.Tensor, valid: torch.Tensor):
        t = self.tsn
        heads, d = t.spec.heads, t.spec.d_model
        dk = d // heads
        bias = (valid[None, :] - 1.0) * 1e9 - t.slopes[:, None] * age[None, :]  # [H, C]
        bias = torch.cat([bias, torch.zeros(heads, 1)], dim=1)[:, None, :]  # [H, 1, C+1], self at distance 0
        h = t.inp(x)  # [1, d]
        new = []
        for i, layer in enumerate(t.layers):
            q, k, v = layer.qkv(layer.ln1(h)).reshape(3, heads, 1, dk)
            keys = torch.cat([kv[i, 0], k], dim=1)  # [H, C+1, dk]
            vals = torch.cat([kv[i, 1], v], dim=1)
            att = torch.matmul(q, keys.transpose(-1, -2)) * (1.0 / math.sqrt(dk)) + bias  # [H, 1, C+1]
            y = torch.matmul(torch.softmax(att, dim=-1), vals).reshape(1, d)
            h = h + layer.proj(y)
            h = h + layer.ff(layer.ln2(h))
            new.append(torch.stack([k[:, 0], v[:, 0]]))  # [2, H, dk]
        return t.out(t.ln(h)), torch.stack(new)


def count_parameters(m: nn.Module) -> int:
    return sum(p.numel() for p in m.parameters())
