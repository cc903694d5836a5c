"""How the 17 wireless features become the policy network's input: named encodings, recorded in every policy.

The environments observe the 17 features of :mod:`piprl.radio.features` (angles in degrees, SNR in dB with
``MISSING_SNR_DB`` for an undetected path). A network learns badly from those numbers as they are: an angle read
as degrees / 180 jumps from +1 to -1 across 180°, and a missing path at -250 dB sits five scales away from real
readings. An encoding maps ``(B, 17)`` features and ``(B,)`` heading estimates to ``(B, size)`` inputs of order
one. Every policy and checkpoint records the name of the encoding it was trained with (``LearnerConfig.encoding``);
policies from before encodings were named read :data:`DEG_SCALED`.

- :data:`TRIG_WORLD` (the default): per path a detected flag, (cos, sin) of AoA and AoD in the world frame and the
  SNR / 50 dB; the total SNR / 50 dB; the link-state estimate one-hot. Heading along the strongest path's AoA is
  then linear in the inputs: the logit of heading θₖ can be cos θₖ·cos AoA + sin θₖ·sin AoA, since the 36
  actions are world-frame angles.
- :data:`TRIG_BODY`: the same with AoA relative to the robot's heading estimate, and (cos, sin) of that heading.
- :data:`DEG_SCALED`: every feature divided by a scale (angles by 180°, SNRs by 50 dB, the link state by 3): what
  piprl trained with before encodings, kept so that those policies run as they ran.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from piprl.errors import BadValue
from piprl.radio.features import (
    AOA,
    AOD,
    FEATURE_NAMES,
    LINK_STATE,
    MISSING_SNR_DB,
    NUM_FEATURES,
    NUM_PATHS,
    PATH_SNR,
    TOTAL_SNR,
)

SNR_SCALE_DB = 50.0  # detected SNRs run from about -10 dB to 80 dB, so SNR / 50 dB lies in about [-0.2, 1.6]
NUM_LINK_STATES = 4  # 0 outage, 1 LOS, 2 first-order NLOS, 3 second-or-higher-order NLOS

DEG_SCALED = "deg-scaled"
TRIG_WORLD = "trig-world"
TRIG_BODY = "trig-body"
DEFAULT_ENCODING = TRIG_WORLD


def _deg_scale() -> np.ndarray:
    scale = np.ones(NUM_FEATURES, dtype=np.float32)
    scale[AOA] = scale[AOD] = 180.0
    scale[PATH_SNR] = scale[TOTAL_SNR] = SNR_SCALE_DB
    scale[LINK_STATE] = NUM_LINK_STATES - 1
    return scale


DEG_SCALE = _deg_scale()  # DEG_SCALED's divisors, as they were stored in its networks (the ``obs_scale`` buffer)


def _deg_scaled(features: np.ndarray, heading_deg: np.ndarray) -> np.ndarray:
    return features / DEG_SCALE


def _trig(features: np.ndarray, heading_deg: np.ndarray, body: bool) -> np.ndarray:
    f = features.astype(np.float64)
    detected = f[:, PATH_SNR] > MISSING_SNR_DB
    aoa = np.radians(f[:, AOA] - (heading_deg[:, None] if body else 0.0))
    aod = np.radians(f[:, AOD])
    on = detected.astype(np.float64)
    per_path = np.stack([on, on * np.cos(aoa), on * np.sin(aoa), on * np.cos(aod), on * np.sin(aod),
                         np.where(detected, f[:, PATH_SNR] / SNR_SCALE_DB, 0.0)], axis=2)  # (B, paths, 6)
    total = np.where(detected.any(axis=1), f[:, TOTAL_SNR] / SNR_SCALE_DB, 0.0)
    state = np.clip(np.rint(f[:, LINK_STATE]), 0, NUM_LINK_STATES - 1).astype(int)
    parts = [per_path.reshape(len(f), -1), total[:, None], np.eye(NUM_LINK_STATES)[state]]
    if body:
        h = np.radians(heading_deg)
        parts.append(np.stack([np.cos(h), np.sin(h)], axis=1))
    return np.concatenate(parts, axis=1).astype(np.float32)


def _trig_names(body: bool) -> tuple[str, ...]:
    frame = "body" if body else "world"
    per_path = [n for k in range(1, NUM_PATHS + 1) for n in (
        f"path_{k}_detected", f"aoa_{k}_cos_{frame}", f"aoa_{k}_sin_{frame}", f"aod_{k}_cos", f"aod_{k}_sin",
        f"snr_{k}_per_50db")]
    states = [f"link_state_is_{s}" for s in ("outage", "los", "nlos1", "nlos2plus")]
    return (*per_path, "total_snr_per_50db", *states, *(("heading_cos", "heading_sin") if body else ()))


@dataclass(frozen=True)
class Encoding:
    """One named map from features to network inputs.

    Attributes:
        name: what policies record (``LearnerConfig.encoding``).
        input_names: the ``size`` inputs in order. Ranges: detected flags and one-hot link states 0 or 1;
            cosines and sines in [-1, 1] (0 for an undetected path); SNRs / 50 dB in about [-0.2, 1.6] (0 when
            undetected). :data:`DEG_SCALED`'s are the features themselves, divided by :data:`DEG_SCALE`.
    """

    name: str
    input_names: tuple[str, ...]
    _fn: Callable[[np.ndarray, np.ndarray], np.ndarray]

    @property
    def size(self) -> int:
        return len(self.input_names)

    def __call__(self, features: np.ndarray, heading_deg: np.ndarray) -> np.ndarray:
        """``(B, size)`` float32 inputs from ``(B, 17)`` features and ``(B,)`` heading estimates (deg)."""
        features = np.asarray(features, dtype=np.float32).reshape(-1, NUM_FEATURES)
        heading_deg = np.asarray(heading_deg, dtype=np.float64).reshape(len(features))
        return self._fn(features, heading_deg)


ENCODINGS: dict[str, Encoding] = {
    TRIG_WORLD: Encoding(TRIG_WORLD, _trig_names(False), lambda f, h: _trig(f, h, body=False)),
    TRIG_BODY: Encoding(TRIG_BODY, _trig_names(True), lambda f, h: _trig(f, h, body=True)),
    DEG_SCALED: Encoding(DEG_SCALED, tuple(f"{n}_scaled" for n in FEATURE_NAMES), _deg_scaled),
}


def encoding(name: str) -> Encoding:
    """The encoding called ``name`` (a ``ValueError`` naming the known ones otherwise)."""
    try:
        return ENCODINGS[name]
    except (KeyError, TypeError):
        raise BadValue(f"unknown observation encoding {name!r}; piprl knows {', '.join(ENCODINGS)}") from None


def turned_features(features: np.ndarray, heading_deg: np.ndarray, turn_deg: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray]:
    """``(B, 17)`` features and ``(B,)`` heading estimates as seen in a world turned by ``turn_deg`` ``(B,)``:
    every world-frame angle (AoA, AoD, the heading) grows by it, wrapped to (−180, 180]; SNRs and the link state
    stay. A missing path's angles are turned too, which no encoding reads."""
    from piprl.world.robot import wrap_deg

    f = np.array(features, dtype=np.float64)
    t = np.asarray(turn_deg, dtype=np.float64)[:, None]
    f[:, AOA] = wrap_deg(f[:, AOA] + t)
    f[:, AOD] = wrap_deg(f[:, AOD] + t)
    return f.astype(np.asarray(features).dtype), wrap_deg(np.asarray(heading_deg, dtype=np.float64) + t[:, 0])


def headings_deg(infos) -> np.ndarray:
    """``(B,)`` heading estimates (deg) from the environments' ``info`` dicts (their ``program_state``)."""
    return np.array([float(i["program_state"]["pose_estimate"][2]) for i in infos])
