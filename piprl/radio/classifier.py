"""The link-state classifier: WAN's MLP (hidden 10 → 6 → 4 classes) on the estimated paths, trained in PyTorch."""

from __future__ import annotations

import json
from dataclasses import dataclass
from importlib import resources
from itertools import pairwise
from pathlib import Path

import numpy as np

from piprl.files import InputFileError, clip, load_weights
from piprl.radio.measurement import PathEstimate
from piprl.radio.radiomap import LinkState

CLASS_NAMES = ("outage", "LOS", "1-NLOS", "2+-NLOS")
NUM_PATHS = 5
NUM_INPUTS = 3 * NUM_PATHS + 4 * NUM_PATHS + 2 * (NUM_PATHS - 1)  # WAN 15, then 28 of geometry
LAYER_SIZES = (NUM_INPUTS, 10, 6, 4)
# the classifiers that ship, by the name a settings file's ``classifier:`` may give instead of a path: each radio
# world's, trained on its own radio maps (a stored run then names it portably)
SHIPPED = {"wan": "worlds/wan_classifier.pt", "physical": "worlds/physical_classifier.pt",
           "quick": "worlds/quick_classifier.pt"}
DEFAULT_CLASSIFIER = "wan"  # the default radio's (RadioConfig() is the wan world's; docs/radio.md, "Two radio worlds")
WALK_BACK = [LinkState.LOS, LinkState.NLOS1]  # the classes reverse AoA acts on


def classifier_inputs(aoa_deg: np.ndarray, aod_deg: np.ndarray, snr_db: np.ndarray) -> np.ndarray:
    """``(N, 43)`` float32 inputs from ``(N, 5)`` estimates (NaN = undetected, angles in the world frame).

    The first 15 are WAN's: AoA/180 and AoD/180, and each SNR over the strongest detected SNR (floored at
    1 dB so that the ratio keeps its sign and scale when every path is weak). piprl adds the geometry WAN's
    network had to learn from those: per path cos and sin of AoA − AoD − 180° (0 for a LOS path, which
    leaves the transmitter exactly opposite to where it arrives), SNR/50 dB (the absolute level, which the
    ratio hides), a detected flag, and cos and sin of each weaker path's AoA relative to the strongest's
    (the angular spread). Undetected paths read 0 everywhere. On P–U this lifts accuracy from 0.61 to 0.77
    (``piprl radio classifier --report``; docs/radio.md).
    """
    aoa, aod, snr = (np.atleast_2d(np.asarray(a, dtype=float)) for a in (aoa_deg, aod_deg, snr_db))
    heard = np.isfinite(snr)
    peak = np.maximum(np.nanmax(np.where(heard, snr, -np.inf), axis=1, keepdims=True), 1.0)
    bounce = np.radians(aoa - aod - 180.0)
    spread = np.radians(aoa[:, 1:] - aoa[:, :1])
    x = np.concatenate([aoa / 180.0, aod / 180.0, snr / peak,
                        np.where(heard, np.cos(bounce), 0.0), np.where(heard, np.sin(bounce), 0.0), snr / 50.0,
                        heard.astype(float),
                        np.where(heard[:, 1:], np.cos(spread), 0.0), np.where(heard[:, 1:], np.sin(spread), 0.0)],
                       axis=1)
    return np.nan_to_num(x, nan=0.0, posinf=0.0, neginf=0.0).astype(np.float32)


def make_model():
    """The PyTorch module: Linear-ReLU layers of :data:`LAYER_SIZES`, logits out (softmax in the loss)."""
    import torch.nn as nn

    layers: list[nn.Module] = []
    for i, (a, b) in enumerate(pairwise(LAYER_SIZES)):
        layers.append(nn.Linear(a, b))
        if i < len(LAYER_SIZES) - 2:
            layers.append(nn.ReLU())
    return nn.Sequential(*layers)


@dataclass(frozen=True)
class LinkStateClassifier:
    """A trained classifier, evaluated in NumPy so the environment step needs no PyTorch call.

    Attributes:
        weights: per layer, ``(out, in)`` weight and ``(out,)`` bias arrays.
        info: how it was trained and how it scored (data, seeds, accuracy).
    """

    weights: tuple[tuple[np.ndarray, np.ndarray], ...]
    info: dict

    def probabilities(self, x: np.ndarray) -> np.ndarray:
        """``(N, 4)`` class probabilities for ``(N, 43)`` inputs (:func:`classifier_inputs`)."""
        h = np.asarray(x, dtype=np.float64)
        for i, (w, b) in enumerate(self.weights):
            h = h @ w.T + b
            if i < len(self.weights) - 1:
                h = np.maximum(h, 0.0)
        h = np.exp(h - h.max(axis=1, keepdims=True))
        return h / h.sum(axis=1, keepdims=True)

    def predict(self, estimate: PathEstimate, bias: float = 0.0) -> int:
        """The link-state estimate (0 outage, 1 LOS, 2 1-NLOS, 3 2+-NLOS) for one path estimate, decided by
        :func:`decide` with ``bias``."""
        if estimate.num_detected == 0:
            return 0  # nothing heard: outage by definition, whatever the weights say
        x = classifier_inputs(estimate.aoa_deg, estimate.aod_deg, estimate.snr_db)
        return int(decide(self.probabilities(x), bias)[0])

    @classmethod
    def from_model(cls, model, info: dict) -> LinkStateClassifier:
        linear = [m for m in model if hasattr(m, "weight")]
        return cls(tuple((m.weight.detach().double().numpy(), m.bias.detach().double().numpy())
                         for m in linear), info)

    def save(self, path: str | Path) -> None:
        """A PyTorch checkpoint (tensors and a JSON string only, loadable with ``weights_only=True``)."""
        import torch

        state = {f"layer{i}.{n}": torch.from_numpy(a.copy()) for i, (w, b) in enumerate(self.weights)
                 for n, a in (("weight", w), ("bias", b))}
        torch.save({"state": state, "info": json.dumps(self.info)}, path)

    @classmethod
    def load(cls, path: str | Path | None = None, radio=None) -> LinkStateClassifier:
        """Load a checkpoint; without ``path``, a shipped one: the one trained under ``radio`` (a
        :class:`~piprl.radio.config.RadioConfig`) if one was, else the default radio's (:func:`shipped_for`)."""

        if path is None:
            return cls.load(shipped_for(radio))
        path = classifier_file(path)
        ckpt = load_weights(path, "link-state classifier", max_bytes=1024 * 1024)  # the shipped one is 5 kB
        n = len(LAYER_SIZES) - 1
        try:
            weights = tuple((ckpt["state"][f"layer{i}.weight"].numpy(), ckpt["state"][f"layer{i}.bias"].numpy())
                            for i in range(n))
            info = json.loads(ckpt["info"])
            if not isinstance(info, dict):
                raise TypeError(f"its info is a {type(info).__name__}")
        except (KeyError, TypeError, AttributeError, ValueError, RecursionError) as e:
            raise InputFileError(path, f"not a link-state classifier ({type(e).__name__}: {clip(str(e), 80)})"
                                 ) from None
        shapes = tuple(w.shape for w, _ in weights) + tuple(b.shape for _, b in weights)
        if shapes != tuple((b, a) for a, b in pairwise(LAYER_SIZES)) + tuple((b,) for b in LAYER_SIZES[1:]):
            raise InputFileError(path, f"holds a classifier for {weights[0][0].shape[-1]} inputs (layers "
                                       f"{[tuple(w.shape) for w, _ in weights]}); this piprl's has {LAYER_SIZES[0]} "
                                       f"(layers {LAYER_SIZES}; retrain it: piprl radio classifier --train)")
        if not all(np.isfinite(a).all() for w in weights for a in w):
            raise InputFileError(path, "holds weights that are not finite")
        return cls(weights, info)


def decide(probabilities: np.ndarray, bias: float = 0.0) -> np.ndarray:
    """``(N,)`` classes from ``(N, 4)`` probabilities: the most probable after ``bias`` is added to the log-odds of
    LOS and first-order NLOS (``SimConfig.link_state_bias``).

    The agents act on one boundary, between the classes whose strongest path can be walked back along (LOS,
    first-order NLOS: reverse AoA) and the rest, and a first-order receiver misread as higher-order costs more
    than the reverse. The bias moves only that boundary; LOS against first-order NLOS stays the argmax's.
    0 is the plain argmax.
    """
    with np.errstate(divide="ignore"):
        score = np.log(np.asarray(probabilities, dtype=float))
    score[:, WALK_BACK] += bias
    return np.argmax(score, axis=1)


def shipped_for(radio=None) -> str:
    """The name of the shipped classifier trained under ``radio`` (a :class:`~piprl.radio.config.RadioConfig`), or
    the default radio's (``wan``) when none was: a setting left at ``classifier: null`` reads link states with the
    classifier of its own radio world, as a run from before the wan world was the default (in the quick world) did."""
    if radio is not None:
        digest = radio.digest()
        for name in SHIPPED:
            if LinkStateClassifier.load(name).info.get("radio_config") == digest:
                return name
    return DEFAULT_CLASSIFIER


def classifier_file(name_or_path: str | Path) -> Path:
    """A ``classifier`` setting as a file: a shipped classifier by name (:data:`SHIPPED`), or the path itself."""
    if str(name_or_path) in SHIPPED:
        return Path(str(resources.files("piprl.radio") / "data" / SHIPPED[str(name_or_path)]))
    return Path(name_or_path)


def default_weights_path() -> Path:
    """Where the shipped weights live in the source tree (``piprl/radio/data``)."""
    return Path(__file__).parent / "data" / SHIPPED[DEFAULT_CLASSIFIER]


def train(x: np.ndarray, y: np.ndarray, epochs: int = 60, lr: float = 3e-3, batch: int = 256,
          seed: int = 0, class_balanced: bool = False):
    """Train the MLP with Adam on cross-entropy; returns the PyTorch model.

    ``class_balanced`` weights the loss by inverse class frequency. Off by default: the classes' shares on
    the test maps are close to the training maps', and the plain loss scored higher there (docs/radio.md).
    """
    import torch

    torch.manual_seed(seed)
    model = make_model()
    xt, yt = torch.from_numpy(np.asarray(x, np.float32)), torch.from_numpy(np.asarray(y, np.int64))
    counts = torch.bincount(yt, minlength=len(CLASS_NAMES)).clamp(min=1).float()
    weight = (counts.sum() / counts) / len(CLASS_NAMES) if class_balanced else None
    loss_fn = torch.nn.CrossEntropyLoss(weight=weight)
    opt = torch.optim.Adam(model.parameters(), lr=lr)
    gen = torch.Generator().manual_seed(seed)
    for _ in range(epochs):
        order = torch.randperm(len(xt), generator=gen)
        for i in range(0, len(xt), batch):
            idx = order[i:i + batch]
            opt.zero_grad()
            loss_fn(model(xt[idx]), yt[idx]).backward()
            opt.step()
    return model


def confusion(y_true: np.ndarray, y_pred: np.ndarray, n: int = len(CLASS_NAMES)) -> np.ndarray:
    """``(n, n)`` counts, rows true class, columns predicted."""
    m = np.zeros((n, n), dtype=int)
    np.add.at(m, (np.asarray(y_true), np.asarray(y_pred)), 1)
    return m
