"""Compare our Bowlus radio map with WAN's Wireless InSite reference: link states and strongest-path SNR."""

from __future__ import annotations

import csv
import dataclasses
import gzip
from importlib import resources
from pathlib import Path

import numpy as np

from piprl.files import MAX_TEXT_BYTES, InputFileError, regular_file
from piprl.radio.cache import load_or_build
from piprl.radio.classifier import CLASS_NAMES, confusion
from piprl.radio.config import RadioConfig
from piprl.radio.measurement import BeamSweep
from piprl.world.maps import load_bundled


def bundled_wan_csv() -> Path:
    """The copy of WAN's Bowlus transmitter-3 output that piprl ships (with its NOTICE beside it)."""
    return Path(str(resources.files("piprl.radio") / "data" / "wan_bowlus" / "Bowlus_Tx_3_beam_search.csv.gz"))


def read_wan_csv(path: Path) -> dict[str, np.ndarray]:
    """WAN's beam-search CSV: receiver x, y (m), link state, and the 5 estimated paths (an ``InputFileError``
    naming the file when it is not one)."""
    path = regular_file(path)
    opener = gzip.open if path.suffix == ".gz" else open
    try:
        with opener(path, "rt") as f:
            text = f.read(MAX_TEXT_BYTES + 1)
        if len(text) > MAX_TEXT_BYTES:
            raise InputFileError(path, "larger than 64 MiB of text")
        rows = list(csv.DictReader(text.splitlines()))
        col = lambda k: np.array([float(r[k]) for r in rows])  # noqa: E731
        return {"xy": np.c_[col("rxPos_1"), col("rxPos_2")], "link_state": col("linkState").astype(int),
                "snr_db": np.stack([col(f"snrResult_{k}") for k in range(1, 6)], axis=1),
                "aoa_deg": np.stack([col(f"aoaAzResult_{k}") for k in range(1, 6)], axis=1)}
    except (OSError, EOFError, UnicodeDecodeError, KeyError, TypeError, ValueError, csv.Error) as e:
        if isinstance(e, InputFileError):
            raise
        raise InputFileError(path, f"not WAN's beam-search CSV (rxPos_1, rxPos_2, linkState, snrResult_k, "
                                   f"aoaAzResult_k: {type(e).__name__})") from None


WAN_TX3_XY_M = (7.3, -9.3)  # WAN's "Tx 3": the third row of its position file (docs/radio.md)


def receivers_on_lattice(rm, wan_xy_m: np.ndarray) -> np.ndarray:
    """``(M,)`` index of each WAN receiver in ``rm``'s receiver lattice, -1 where our plan has no free cell.

    The lattices coincide (0.15 m, same origin), so positions match to the centimetre."""
    index = {(round(x, 2), round(y, 2)): i for i, (x, y) in enumerate(rm.paths.rx_xy_m)}
    return np.array([index.get((round(x, 2), round(y, 2)), -1) for x, y in wan_xy_m])


def compare_with_wan(csv_path: Path, tx_xy_m: tuple[float, float], cache_dir: Path | None = None,
                     config: RadioConfig = RadioConfig(), seed: int = 0) -> dict:
    """Our true link state and strongest-path SNR against WAN's, on WAN's receivers.

    Our receiver lattice coincides with WAN's (0.15 m, same origin), so positions match exactly; WAN
    receivers on cells our plan marks non-free are counted and left out. Returns the figures as plain values:
    ``confusion`` (rows WAN, columns ours: outage, LOS, 1-NLOS, 2+-NLOS), ``same_class``, ``recall`` per WAN
    class, ``outage_share`` (ours and WAN's), ``los_agreement`` (LOS vs NLOS where neither is outage) and
    ``median_snr_db`` per WAN class (WAN's estimate, ours estimated by the same beam sweep, ours ray-traced).
    """
    wan = read_wan_csv(csv_path)
    plan = load_bundled("Bowlus")
    rm = load_or_build(plan, tx_xy_m, config, cache_dir)
    ours = receivers_on_lattice(rm, wan["xy"])
    matched = ours >= 0
    theirs_state, our_state = wan["link_state"][matched], rm.link_state[ours[matched]]
    m = confusion(theirs_state, our_state)
    both = (theirs_state > 0) & (our_state > 0)
    rng, sweep = np.random.default_rng(seed), BeamSweep(radio=config)
    est_snr = np.array([np.nanmax(np.r_[sweep.estimate(sweep.measure(rm.channel_at(*xy), 0.0, rng), 0.0).snr_db,
                                        -np.inf]) for xy in rm.paths.rx_xy_m[ours[matched]]])
    true_snr = rm.strongest_snr_db[ours[matched]]

    def median(v: np.ndarray) -> float | None:
        v = v[np.isfinite(v)]
        return round(float(np.median(v)), 1) if len(v) else None

    return {
        "transmitter_xy_m": [float(v) for v in tx_xy_m], "wan_receivers": len(ours), "matched": int(matched.sum()),
        "confusion": m.tolist(),
        "same_class": round(float((theirs_state == our_state).mean()), 4),
        "recall": {CLASS_NAMES[c]: round(float(m[c, c] / max(m[c].sum(), 1)), 4) for c in range(4)},
        "outage_share": {"piprl": round(float((our_state == 0).mean()), 4),
                         "wan": round(float((theirs_state == 0).mean()), 4)},
        "los_agreement": round(float(((theirs_state == 1) == (our_state == 1))[both].mean()), 4),
        "median_snr_db": {CLASS_NAMES[c]: {"wan_estimated": median(wan["snr_db"][matched][theirs_state == c, 0]),
                                           "piprl_estimated": median(est_snr[theirs_state == c]),
                                           "piprl_traced": median(true_snr[theirs_state == c])}
                          for c in (1, 2, 3)},
        "radio_config": dataclasses.asdict(config),
    }


def report_markdown(r: dict) -> str:
    """The comparison as a Markdown report."""
    x, y = r["transmitter_xy_m"]
    lines = [
        f"# Bowlus, transmitter at ({x:.2f}, {y:.2f}) m: piprl (Sionna RT) against WAN (Wireless InSite)", "",
        f"WAN receivers: {r['wan_receivers']}; on our lattice: {r['matched']} "
        f"({r['matched'] / r['wan_receivers']:.1%}); the rest sit on cells the plan marks non-navigable.", "",
        "Link state, rows WAN, columns piprl:", "",
        "| WAN \\ piprl | " + " | ".join(CLASS_NAMES) + " |", "|---|" + "---|" * len(CLASS_NAMES),
        *(f"| {CLASS_NAMES[i]} | " + " | ".join(str(v) for v in row) + " |" for i, row in enumerate(r["confusion"])),
        "",
        f"Same class: {r['same_class']:.1%}. Recall of WAN's classes: "
        + ", ".join(f"{k} {v:.1%}" for k, v in r["recall"].items())
        + f". Outage: {r['outage_share']['piprl']:.1%} of receivers (WAN {r['outage_share']['wan']:.1%}). "
        f"LOS-vs-NLOS agreement where neither is outage: {r['los_agreement']:.1%}.", "",
        "Median strongest-path SNR (dB) by WAN's class:", "",
        "| class | WAN (estimated) | piprl estimated | piprl ray-traced, beamformed |", "|---|---|---|---|",
    ]
    for c, v in r["median_snr_db"].items():
        lines.append(f"| {c} | {v['wan_estimated']} | {v['piprl_estimated']} | {v['piprl_traced']} |")
    return "\n".join(lines)
