"""The network graphs of each configuration, as data (the trainer, the exporter and the manifest all
read these; the runtime reads the manifest).

Configurations:

- ``full``: the SIMU-Cap method (paper sec. 2): learnable RNN initialisation for every LSTM, the
  global feature extractor (GFE), the pseudo-velocity regression network (VRN), the three region
  sub-models, the pose regression network (PRN), the contact network (CFN), the velocity estimation
  network (VEN) and the trajectory scale network (TSN).
- ``kinematic``: ``full`` without the TSN (the pipeline without the physics stage's trajectory).
- ``old``: the paper's "old method" baseline, read as a PIP-style stack (Yi et al. 2022): one pose
  LSTM over all six sensors, CFN and VEN, all zero-initialised; no GFE, VRN, regions or learnable
  initialisation.
- ``old_tsn``: ``old`` + TSN (the paper's "Old Method + TSN" row).

Each network is a :class:`NetSpec`: named inputs (optionally a subset of positions of another
tensor — the selection is done inside the exported graph), named outputs, sizes. Names are global:
``x`` is the normalised input, ``init_pose`` / ``init_vel`` the init-net inputs, every other name is
the output of exactly one network. The order of ``nets`` is the evaluation order.

Sizes (paper sec. 3.2): init FCN 2 x 128 ReLU; VRN MLP 256-128-64 + 2-layer LSTM; region sub-models
"identical to the VRN"; PRN 2-layer LSTM 256. The paper gives no size for the VRN's LSTM, CFN, VEN
or GFE: the LSTMs all use the paper's "two-layer LSTM with 256 hidden units", CFN/VEN/PRN a single
256 ReLU input layer (PIP's shape), GFE 72-256-128 ReLU per frame (see nets.py). TSN (sec. 2.5):
4 encoder layers, 8 heads, model width 512 (``tsn`` below; window 40 frames as TIP).
"""
from __future__ import annotations

import copy
from dataclasses import asdict, dataclass, field
from typing import Dict, List, Optional, Tuple

from . import layout as L


@dataclass
class InputSpec:
    name: str
    #: Positions taken from the named tensor (None = all of it).
    index: Optional[List[int]] = None


@dataclass
class NetSpec:
    name: str
    #: "mlp" (stateless, per frame) or "rnn" (MLP + LSTM + linear head).
    kind: str
    inputs: List[InputSpec]
    #: Output name -> width; "activation" says how the exported graph post-processes it.
    outputs: Dict[str, int]
    mlp: List[int]
    hidden: int = 256
    layers: int = 2
    #: Inputs of the init FCN (None: zero initial state).
    init: Optional[List[str]] = None
    init_hidden: Tuple[int, int] = (128, 128)
    #: Output name -> "sigmoid" for outputs trained as logits.
    activation: Dict[str, str] = field(default_factory=dict)
    meaning: str = ""


@dataclass
class TsnSpec:
    window: int = 40
    d_model: int = 512
    heads: int = 8
    layers: int = 4
    ff: int = 1024
    dropout: float = 0.0


@dataclass
class Config:
    name: str
    nets: List[NetSpec]
    tsn: Optional[TsnSpec]
    #: Training window (frames) and the other optimiser settings (paper sec. 3.2).
    window: int = 180
    batch: int = 64
    lr: float = 1e-4
    epochs: int = 100
    patience: int = 10
    tiny: bool = False

    def to_json(self) -> dict:
        return asdict(self)


def _x(sensors=None) -> InputSpec:
    return InputSpec("x", None if sensors is None else L.x_indices(sensors))


def _full_nets() -> List[NetSpec]:
    nets = [
        NetSpec("gfe", "mlp", [_x()], {"g": 128}, mlp=[256], meaning="global features of all six sensors"),
        NetSpec(
            "vrn", "rnn", [_x(), InputSpec("g")], {"vel": L.VEL_DIM}, mlp=[256, 128, 64],
            init=["init_pose", "init_vel"], meaning="pseudo-velocities of the sensor sites (eqs. 1-2)",
        ),
    ]
    for region, r in L.REGIONS.items():
        nj = len(r["joints"])
        nets.append(NetSpec(
            f"region_{region}", "rnn",
            [_x(r["sensors"]), InputSpec("vel", L.vel_indices(r["sensors"])), InputSpec("g")],
            {f"rot_{region}": 6 * nj, f"lvel_{region}": 3 * nj}, mlp=[256, 128, 64], init=["init_pose"],
            meaning=f"{region} region: 6D rotations of joints {list(r['joints'])} and their root-relative velocities",
        ))
    nets += [
        NetSpec(
            "prn", "rnn", [_x(), InputSpec("vel")] + [InputSpec(f"rot_{r}") for r in L.REGIONS],
            {"pose": L.POSE_DIM}, mlp=[256], init=["init_pose"],
            meaning="full-body pose from the IMU data, pseudo-velocities and region rotations (eqs. 7-8)",
        ),
        NetSpec(
            "cfn", "rnn", [_x(L.CONTACT_SENSORS)], {"contact": 2}, mlp=[256], init=["init_pose"],
            activation={"contact": "sigmoid"}, meaning="foot contact probabilities (eqs. 5-6)",
        ),
        NetSpec(
            "ven", "rnn", [_x(), InputSpec("g")], {"jvel": 72}, mlp=[256], init=["init_pose"],
            meaning="joint velocities in the root frame (eqs. 3-4)",
        ),
    ]
    return nets


def _old_nets() -> List[NetSpec]:
    return [
        NetSpec("prn", "rnn", [_x()], {"pose": L.POSE_DIM}, mlp=[256], meaning="full-body pose (PIP-style)"),
        NetSpec("cfn", "rnn", [_x(L.CONTACT_SENSORS)], {"contact": 2}, mlp=[256],
                activation={"contact": "sigmoid"}, meaning="foot contact probabilities"),
        NetSpec("ven", "rnn", [_x()], {"jvel": 72}, mlp=[256], meaning="joint velocities in the root frame"),
    ]


CONFIGS = ("full", "kinematic", "old", "old_tsn")


def _shrink(cfg: Config) -> Config:
    """The ``--tiny`` variant: same graph, every width 16 or less, one TSN layer; trains in seconds."""
    cfg = copy.deepcopy(cfg)
    for n in cfg.nets:
        n.mlp = [16 for _ in n.mlp]
        n.hidden = 16
        n.init_hidden = (16, 16)
        if "g" in n.outputs:
            n.outputs["g"] = 8
    if cfg.tsn is not None:
        cfg.tsn = TsnSpec(window=8, d_model=16, heads=2, layers=1, ff=32)
    cfg.window, cfg.batch, cfg.epochs, cfg.patience, cfg.tiny = 32, 8, 2, 10, True
    return cfg


def get_config(name: str, tiny: bool = False) -> Config:
    if name == "full":
        cfg = Config("full", _full_nets(), TsnSpec())
    elif name == "kinematic":
        cfg = Config("kinematic", _full_nets(), None)
    elif name == "old":
        cfg = Config("old", _old_nets(), None)
    elif name == "old_tsn":
        cfg = Config("old_tsn", _old_nets(), TsnSpec())
    else:
        raise ValueError(f"unknown config {name!r}; one of {', '.join(CONFIGS)}")
    return _shrink(cfg) if tiny else cfg
