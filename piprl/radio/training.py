"""Data and training for the link-state classifier: estimated paths at random receivers of task radio maps."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from piprl.radio.classifier import CLASS_NAMES, LinkStateClassifier, classifier_inputs, confusion, decide, train
from piprl.radio.measurement import BeamSweep
from piprl.radio.radiomap import RadioMap


@dataclass(frozen=True)
class ClassifierData:
    """``(N, 43)`` classifier inputs (:func:`~piprl.radio.classifier.classifier_inputs`), ``(N,)`` link states."""

    x: np.ndarray
    y: np.ndarray


def sample_estimates(radio_maps: Iterable[RadioMap], per_map: int, seed: int, desc: str = "estimates"
                     ) -> ClassifierData:
    """Measure and estimate at ``per_map`` random receivers of each radio map, with a random heading.

    The robot's heading is known exactly here, so the data isolates the link-state question.
    """
    rng = np.random.default_rng(seed)
    sweep = BeamSweep()
    xs, ys = [], []
    maps = list(radio_maps)
    with tqdm(total=len(maps) * per_map, desc=desc, unit="query") as bar:
        for rm in maps:
            idx = rng.choice(len(rm.paths.rx_xy_m), size=min(per_map, len(rm.paths.rx_xy_m)), replace=False)
            for i in idx:
                heading = float(rng.uniform(-180, 180))
                est = sweep.estimate(sweep.measure(rm.channel_at(*rm.paths.rx_xy_m[i]), heading, rng), heading)
                xs.append(classifier_inputs(est.aoa_deg, est.aod_deg, est.snr_db)[0])
                ys.append(int(rm.link_state[i]))
            bar.update(len(idx))
    return ClassifierData(np.stack(xs), np.array(ys))


def evaluate(clf: LinkStateClassifier, data: ClassifierData, bias: float = 0.0) -> dict:
    """Accuracy, per-class recall and the confusion matrix (rows true, columns predicted) of the classes
    :func:`~piprl.radio.classifier.decide` gives with ``bias``."""
    detected = np.abs(data.x).sum(axis=1) > 0
    pred = np.where(detected, decide(clf.probabilities(data.x), bias), 0)
    m = confusion(data.y, pred)
    recall = {CLASS_NAMES[c]: round(float(m[c, c] / m[c].sum()), 3) if m[c].sum() else None
              for c in range(len(CLASS_NAMES))}
    return {"accuracy": round(float((pred == data.y).mean()), 4), "recall": recall,
            "confusion": m.tolist(), "samples": len(data.y)}


def fit(train_data: ClassifierData, test_data: ClassifierData, seed: int, info: dict) -> LinkStateClassifier:
    model = train(train_data.x, train_data.y, seed=seed)
    clf = LinkStateClassifier.from_model(model, info)
    report = {"train": evaluate(clf, train_data), "test": evaluate(clf, test_data)}
    return LinkStateClassifier(clf.weights, {**info, **report})
