"""Compare our Bowlus radio map with WAN's Wireless InSite reference: link states and strongest-path SNR."""

from __future__ import annotations

import csv
import gzip
from pathlib import Path

import numpy as np

from piprl.radio.cache import load_or_build
from piprl.radio.classifier import CLASS_NAMES, confusion
from piprl.radio.config import RadioConfig
from piprl.radio.measurement import BeamSweep
from piprl.world.maps import load_bundled


def read_wan_csv(path: Path) -> dict[str, np.ndarray]:
    """WAN's beam-search CSV: receiver x, y (m), link state, and the 5 estimated paths."""
    opener = gzip.open if path.suffix == ".gz" else open
    with opener(path, "rt") as f:
        rows = list(csv.DictReader(f))
    col = lambda k: np.array([float(r[k]) for r in rows])  # noqa: E731
    return {"xy": np.c_[col("rxPos_1"), col("rxPos_2")], "link_state": col("linkState").astype(int),
            "snr_db": np.stack([col(f"snrResult_{k}") for k in range(1, 6)], axis=1),
            "aoa_deg": np.stack([col(f"aoaAzResult_{k}") for k in range(1, 6)], axis=1)}


def compare_with_wan(csv_path: Path, tx_xy_m: tuple[float, float], cache_dir: Path | None = None,
                     config: RadioConfig = RadioConfig(), seed: int = 0) -> str:
    """A Markdown report: confusion of our true link state against WAN's, and median SNRs per class.

    Our receiver lattice coincides with WAN's (0.15 m, same origin), so positions match exactly; WAN
    receivers on cells our plan marks non-free are reported and left out.
    """
    wan = read_wan_csv(csv_path)
    plan = load_bundled("Bowlus")
    rm = load_or_build(plan, tx_xy_m, config, cache_dir)
    index = {(round(x, 2), round(y, 2)): i for i, (x, y) in enumerate(rm.paths.rx_xy_m)}
    ours = np.array([index.get((round(x, 2), round(y, 2)), -1) for x, y in wan["xy"]])
    matched = ours >= 0
    theirs_state, our_state = wan["link_state"][matched], rm.link_state[ours[matched]]
    m = confusion(theirs_state, our_state)
    both = (theirs_state > 0) & (our_state > 0)
    los_agree = float(((theirs_state == 1) == (our_state == 1))[both].mean())
    rng, sweep = np.random.default_rng(seed), BeamSweep(radio=config)
    est_snr = np.array([np.nanmax(np.r_[sweep.estimate(sweep.measure(rm.channel_at(*xy), 0.0, rng), 0.0).snr_db,
                                        -np.inf]) for xy in rm.paths.rx_xy_m[ours[matched]]])
    true_snr = rm.strongest_snr_db[ours[matched]]
    lines = [
        f"# Bowlus, transmitter at ({tx_xy_m[0]:.2f}, {tx_xy_m[1]:.2f}) m: piprl (Sionna RT) against WAN "
        "(Wireless InSite)",
        "",
        f"WAN receivers: {len(ours)}; on our lattice: {int(matched.sum())} ({matched.mean():.1%}); "
        "the rest sit on cells the plan marks non-navigable.",
        "",
        "Link state, rows WAN, columns piprl:",
        "",
        "| WAN \\ piprl | " + " | ".join(CLASS_NAMES) + " |",
        "|---|" + "---|" * len(CLASS_NAMES),
        *(f"| {CLASS_NAMES[i]} | " + " | ".join(str(v) for v in row) + " |" for i, row in enumerate(m)),
        "",
        f"Same class: {float((theirs_state == our_state).mean()):.1%}. LOS-vs-NLOS agreement where neither is "
        f"outage: {los_agree:.1%}.",
        "",
        "Median strongest-path SNR (dB) by WAN's class:",
        "",
        "| class | WAN (estimated) | piprl estimated | piprl ray-traced, beamformed |",
        "|---|---|---|---|",
    ]
    for c in (1, 2, 3):
        sel = theirs_state == c
        ok = np.isfinite(est_snr[sel])
        lines.append(f"| {CLASS_NAMES[c]} | {np.median(wan['snr_db'][matched][sel, 0]):.1f} | "
                     f"{np.median(est_snr[sel][ok]) if ok.any() else float('nan'):.1f} | "
                     f"{np.nanmedian(true_snr[sel]):.1f} |")
    return "\n".join(lines)
