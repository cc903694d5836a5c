"""Radio maps: one transmitter's ray-traced paths over a floor plan's receivers, and the true link state."""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum
from functools import cached_property

import numpy as np
from scipy.spatial import cKDTree

from piprl.radio.arrays import ArrayConfig
from piprl.radio.config import RadioConfig
from piprl.radio.measurement import ChannelPaths
from piprl.radio.tracer import TracedPaths


class LinkState(IntEnum):
    """WAN's link states. NLOS order is the fewest interactions (reflections, diffractions and crossings of
    walls or furniture, as ``RadioConfig.crossing_order`` counts them) of any detectable path."""

    OUTAGE = 0
    LOS = 1
    NLOS1 = 2  # first-order NLOS
    NLOS2 = 3  # second- or higher-order NLOS


def beamformed_snr_db(power_dbm: np.ndarray, radio: RadioConfig, arrays: ArrayConfig = ArrayConfig()
                      ) -> np.ndarray:
    """SNR of paths with the best transmit beam and full receive-array gain (12 + 9 dB for WAN's arrays)."""
    peak_gain_db = 10 * np.log10(arrays.tx_columns * arrays.tx_rows * arrays.rx_elements)
    return power_dbm + peak_gain_db - radio.noise_power_dbm


def true_link_state(paths: TracedPaths, radio: RadioConfig) -> np.ndarray:
    """``(N,)`` int8 :class:`LinkState` per receiver: the lowest NLOS order of any detectable path
    (:func:`~piprl.radio.tracer.path_order`, which counts crossings of walls and furniture as
    ``radio.crossing_order`` says).

    A path is detectable when its beamformed SNR reaches ``radio.outage_snr_db``: -10 dB by default,
    about -112 dBm received with isotropic antennas and about the detection limit of the WAN estimator
    (-9 to -11 dB depending on the transmit beam). No detectable path is outage.
    """
    snr = beamformed_snr_db(paths.power_dbm, radio)
    detectable = np.nan_to_num(snr, nan=-np.inf) >= radio.outage_snr_db
    fewest = np.where(detectable, paths.nlos_order, np.iinfo(np.int8).max).min(axis=1)
    state = np.select([fewest == 0, fewest == 1, fewest < np.iinfo(np.int8).max],
                      [LinkState.LOS, LinkState.NLOS1, LinkState.NLOS2], LinkState.OUTAGE)
    return state.astype(np.int8)


@dataclass(frozen=True, eq=False)
class RadioMap:
    """One transmitter's paths on the receiver lattice of one floor plan.

    Attributes:
        plan_name: the floor plan's name.
        tx_xy_m: transmitter position (its height is ``config.tx_height_m``).
        config: the radio configuration it was traced with.
        paths: the traced paths, ``N`` receivers × ``P`` slots, strongest first.
    """

    plan_name: str
    tx_xy_m: tuple[float, float]
    config: RadioConfig
    paths: TracedPaths

    @cached_property
    def link_state(self) -> np.ndarray:
        """``(N,)`` true link state per receiver."""
        return true_link_state(self.paths, self.config)

    @cached_property
    def strongest_snr_db(self) -> np.ndarray:
        """``(N,)`` beamformed SNR of each receiver's strongest path (NaN without paths)."""
        return beamformed_snr_db(self.paths.power_dbm[:, 0], self.config)

    @cached_property
    def _tree(self) -> cKDTree:
        return cKDTree(self.paths.rx_xy_m)

    def nearest(self, x_m, y_m) -> np.ndarray:
        """Index of the nearest receiver of the lattice to each world point."""
        if np.ndim(x_m) == 0 and np.ndim(y_m) == 0:  # one point (the simulator's hot path): no arrays to build
            return np.asarray(self._tree.query((x_m, y_m))[1])
        _, i = self._tree.query(np.c_[np.ravel(x_m), np.ravel(y_m)])
        return i.reshape(np.shape(x_m))

    def link_state_at(self, x_m: float, y_m: float) -> LinkState:
        return LinkState(int(self.link_state[self.nearest(x_m, y_m)]))

    def channel_at(self, x_m: float, y_m: float) -> ChannelPaths:
        """The multipath at a world point: the nearest lattice receiver's paths, with each path's phase
        advanced for the offset from that receiver (plane waves), so small moves change the channel."""
        i = int(self.nearest(x_m, y_m))
        p = self.paths
        ok = np.isfinite(p.power_dbm[i])
        dx, dy = x_m - p.rx_xy_m[i, 0], y_m - p.rx_xy_m[i, 1]
        aoa = np.radians(p.aoa_deg[i, ok])
        k = 2 * np.pi / self.config.wavelength_m
        # a wave arriving from direction aoa travels along -aoa: moving towards its source shortens the path
        phase = p.phase_rad[i, ok] + k * (dx * np.cos(aoa) + dy * np.sin(aoa))
        return ChannelPaths(p.power_dbm[i, ok], phase, p.delay_s[i, ok], p.aoa_deg[i, ok], p.aod_deg[i, ok])
