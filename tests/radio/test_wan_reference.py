"""WAN's receivers found on our receiver lattice."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from piprl.radio.wan_reference import receivers_on_lattice


def test_wan_receivers_are_matched_to_the_lattice_to_the_centimetre():
    lattice = np.array([[0.05, -0.10], [0.20, -0.10], [0.05, -0.25]])
    radio_map = SimpleNamespace(paths=SimpleNamespace(rx_xy_m=lattice))
    wan = np.array([[0.2, -0.1], [0.05, -0.25000001], [0.35, -0.10], [0.05, -0.1]])  # the third is off our lattice
    assert receivers_on_lattice(radio_map, wan).tolist() == [1, 2, -1, 0]
