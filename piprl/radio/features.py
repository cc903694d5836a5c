"""The 17 wireless features the policies and programs read: 5 AoA, 5 AoD, 5 SNR, total SNR, link state."""

from __future__ import annotations

import numpy as np

from piprl.radio.measurement import PathEstimate

MISSING_SNR_DB = -250.0  # PIRL's value for an undetected path
NUM_PATHS = 5
FEATURE_NAMES: tuple[str, ...] = (
    *(f"aoa_{k}_deg" for k in range(1, NUM_PATHS + 1)),
    *(f"aod_{k}_deg" for k in range(1, NUM_PATHS + 1)),
    *(f"snr_{k}_db" for k in range(1, NUM_PATHS + 1)),
    "total_snr_db",
    "link_state_estimate",
)
NUM_FEATURES = len(FEATURE_NAMES)
# where each group sits in the feature vector (and in the environments' observations)
AOA = slice(0, NUM_PATHS)  # deg, strongest path first
AOD = slice(NUM_PATHS, 2 * NUM_PATHS)  # deg
PATH_SNR = slice(2 * NUM_PATHS, 3 * NUM_PATHS)  # dB, MISSING_SNR_DB for an undetected path
TOTAL_SNR = FEATURE_NAMES.index("total_snr_db")  # dB
LINK_STATE = FEATURE_NAMES.index("link_state_estimate")  # 0 outage, 1 LOS, 2 first-order NLOS, 3 2+-NLOS


def total_snr_db(snr_db: np.ndarray) -> float:
    """``10·log10 Σ 10^(SNR/10)`` over detected paths; ``MISSING_SNR_DB`` when none is."""
    ok = np.isfinite(snr_db)
    return float(10 * np.log10(np.sum(10 ** (snr_db[ok] / 10)))) if ok.any() else MISSING_SNR_DB


def wireless_features(estimate: PathEstimate, link_state_estimate: int) -> np.ndarray:
    """``(17,)`` float32 in :data:`FEATURE_NAMES` order.

    Undetected paths read AoA = AoD = 0° and SNR = -250 dB (PIRL's convention); angles are world-frame
    degrees in (-180, 180].
    """
    aoa = np.nan_to_num(estimate.aoa_deg[:NUM_PATHS], nan=0.0)
    aod = np.nan_to_num(estimate.aod_deg[:NUM_PATHS], nan=0.0)
    snr = np.nan_to_num(estimate.snr_db[:NUM_PATHS], nan=MISSING_SNR_DB)
    return np.concatenate([aoa, aod, snr, [total_snr_db(estimate.snr_db), float(link_state_estimate)]]
                          ).astype(np.float32)
