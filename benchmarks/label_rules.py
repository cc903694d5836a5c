"""Link-state label rules side by side: agreement with WAN's Bowlus labels, and how well the classifier learns each.

A receiver's link state depends on how a path through a wall or a piece of furniture counts. Rules compared:

- ``one``, ``second``, ``none``: the values of ``RadioConfig.crossing_order`` (a crossing counts one
  interaction, like a bounce; it makes the path at least second order, the default; it counts nothing); the
  class is the lowest order among detectable paths (:func:`~piprl.radio.radiomap.true_link_state`);
- ``walls second``: a wall crossing makes the path at least second order, a furniture crossing counts one;
- ``strongest one``, ``strongest second``: the class of the strongest detectable path alone (WAN's README:
  "if the strongest path is LOS or NLOS"), with either count;
- ``five strongest second``: the lowest order among the five strongest detectable paths, crossings counted as
  ``second`` counts them: as many paths as WAN's estimator reports, so a weaker path it cannot report does not
  decide the class.

For each rule: same class with WAN on Bowlus (transmitter 3), then the classifier trained as ``piprl radio
classifier --train`` trains it (500 estimates per task radio map of A–O, seed 0) and tested on P–U (seed 1),
all rules on the same estimates and the radio maps of the configured ``crossing_order`` (which decides what
the tracer keeps: the strongest path of order 0 and of order 1 always). ``--save RULE --out W.pt`` keeps that
rule's classifier, for ``--set classifier=W.pt`` on ``piprl evaluate``. About 4 minutes with the radio maps
cached. The last line is JSON.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

import numpy as np

from piprl.radio.classifier import NUM_PATHS
from piprl.radio.radiomap import beamformed_snr_db, true_link_state
from piprl.radio.tracer import REFRACTION, WALL, path_order

RULES = ("one", "second", "none", "walls second", "strongest one", "strongest second", "five strongest second")
WAN_CSV = Path(__file__).resolve().parents[2] / "shared" / "data" / "wan_bowlus" / "Bowlus_Tx_3_beam_search.csv.gz"


def labels(paths, config) -> np.ndarray:
    """``(N, len(RULES))`` link state of each receiver under each rule (0 outage, 1 LOS, 2 1-NLOS, 3 2+-NLOS)."""
    wall_crossing = (paths.interactions == REFRACTION) & (paths.objects == WALL)
    through_wall, furniture_only = wall_crossing.any(-1), np.where(wall_crossing, 0, paths.interactions)
    order = {r: path_order(paths.interactions, r) for r in ("one", "second", "none")}
    order["walls second"] = np.where(through_wall, np.maximum(path_order(furniture_only, "one"), 2), order["one"])
    order = {r: np.where(paths.nlos_order < 0, -1, o).astype(np.int8) for r, o in order.items()}
    snr = beamformed_snr_db(paths.power_dbm, config)
    detectable = np.nan_to_num(snr, nan=-np.inf) >= config.outage_snr_db
    heard = detectable.any(axis=1)
    strongest = np.argmax(detectable, axis=1)  # slots are sorted strongest first
    rows = np.arange(len(heard))
    by_lowest = [true_link_state(dataclasses.replace(paths, nlos_order=order[r]), config) for r in order]
    by_strongest = [np.where(~heard, 0, np.minimum(order[r][rows, strongest], 2) + 1) for r in ("one", "second")]
    # slots are sorted strongest first, so the detectable ones come first
    heard_five = dataclasses.replace(paths, power_dbm=np.where(np.arange(paths.power_dbm.shape[1]) < NUM_PATHS,
                                                                paths.power_dbm, np.nan), nlos_order=order["second"])
    by_five = true_link_state(heard_five, config)
    return np.stack([*by_lowest, *by_strongest, by_five], axis=1).astype(int)


class _Labelled:
    """A radio map whose ``link_state`` packs every rule's label into one integer (base 4), so one pass of
    :func:`~piprl.radio.training.sample_estimates` labels the same estimates under every rule."""

    def __init__(self, rm, config):
        self.paths, self.channel_at = rm.paths, rm.channel_at
        self.link_state = labels(rm.paths, config) @ (4 ** np.arange(len(RULES)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("csv", nargs="?", type=Path, default=WAN_CSV,
                    help=f"WAN's Bowlus_Tx_3_beam_search.csv.gz (default: {WAN_CSV}; without it no Bowlus column)")
    ap.add_argument("--save", choices=RULES, help="keep this rule's classifier (with --out)")
    ap.add_argument("--out", help="where --save writes the classifier weights")
    ap.add_argument("--per-map", type=int, default=500)
    ap.add_argument("--cache-dir", default=None, help="radio-map cache (default $PIPRL_CACHE_DIR or ~/.cache/piprl)")
    args = ap.parse_args()
    if bool(args.save) != bool(args.out):
        ap.error("--save and --out go together")
    if args.per_map < 1:
        ap.error("--per-map must be 1 or more")

    from piprl.cli.radio import _task_jobs
    from piprl.jobs import one_core
    from piprl.radio.cache import load_or_build
    from piprl.radio.classifier import LinkStateClassifier, confusion, train
    from piprl.radio.config import RadioConfig
    from piprl.radio.training import sample_estimates
    from piprl.radio.wan_reference import WAN_TX3_XY_M, read_wan_csv, receivers_on_lattice
    from piprl.world import load_bundled

    one_core()
    config, cache = RadioConfig(), Path(args.cache_dir) if args.cache_dir else None
    rows = {r: {} for r in RULES}
    if not args.csv.is_file():
        print(f"label_rules: no WAN reference at {args.csv}, so no agreement with WAN (pass its path)")
    else:
        wan = read_wan_csv(args.csv)
        rm = load_or_build(load_bundled("Bowlus"), WAN_TX3_XY_M, config, cache)
        ours = receivers_on_lattice(rm, wan["xy"])
        theirs, ls = wan["link_state"][ours >= 0], labels(rm.paths, config)[ours[ours >= 0]]
        for k, r in enumerate(RULES):
            m = confusion(theirs, ls[:, k])
            rows[r]["bowlus_same_class"] = round(float((theirs == ls[:, k]).mean()), 4)
            rows[r]["bowlus_recall"] = [round(float(m[c, c] / max(m[c].sum(), 1)), 3) for c in range(4)]

    def estimates(maps: str, seed: int):
        radio_maps = [_Labelled(load_or_build(load_bundled(s), tx, config, cache), config)
                      for s, txs in _task_jobs(maps).items() for tx in txs]
        data = sample_estimates(radio_maps, args.per_map, seed=seed, desc=f"{maps} estimates")
        return data.x, (data.y[:, None] // 4 ** np.arange(len(RULES))) % 4

    x_train, y_train = estimates("A-O", 0)
    x_test, y_test = estimates("P-U", 1)
    detected = np.abs(x_test).sum(axis=1) > 0
    for k, r in enumerate(RULES):
        clf = LinkStateClassifier.from_model(train(x_train, y_train[:, k], seed=0), {
            "command": f"python benchmarks/label_rules.py --save '{r}' --per-map {args.per_map}",
            "radio_config": config.digest(), "seed": 0, "label_rule": r})
        pred = np.where(detected, np.argmax(clf.probabilities(x_test), axis=1), 0)
        m = confusion(y_test[:, k], pred)
        rows[r].update(classifier_accuracy=round(float((pred == y_test[:, k]).mean()), 4),
                       classifier_recall=[round(float(m[c, c] / max(m[c].sum(), 1)), 3) for c in range(4)],
                       class_shares=[round(float(v), 3) for v in np.bincount(y_test[:, k], minlength=4) / len(pred)])
        if r == args.save:
            clf.save(args.out)
            print(f"wrote {args.out} ({r})")
    print(f"{'rule':<22} {'Bowlus same':>11} {'classifier':>10}  recall outage/LOS/1-NLOS/2+-NLOS   test shares")
    for r, v in rows.items():
        same = f"{v['bowlus_same_class']:.1%}" if "bowlus_same_class" in v else "-"
        print(f"{r:<22} {same:>11} {v['classifier_accuracy']:>10.3f}  "
              + " / ".join(f"{x:.2f}" for x in v["classifier_recall"]) + "   "
              + " / ".join(f"{x:.2f}" for x in v["class_shares"]))
    print(json.dumps({"per_map": args.per_map, "rules": rows}))


if __name__ == "__main__":
    main()
