"""WAN's antenna arrays: three ULA-8 receive panels on the robot, three URA 4×4 transmit panels."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

PANEL_AZIMUTHS_DEG = (0.0, 120.0, -120.0)


def _wrap(a):
    return (np.asarray(a) + 180.0) % 360.0 - 180.0


def element_amplitude(relative_deg: np.ndarray) -> np.ndarray:
    """Panel element pattern (amplitude): power ``cos`` of the angle off boresight in front, 0 behind."""
    return np.sqrt(np.clip(np.cos(np.radians(relative_deg)), 0.0, None))


@dataclass(frozen=True)
class ArrayConfig:
    """Array geometry (WAN): half-wavelength spacing, panels at azimuth 0° and ±120°.

    Attributes:
        rx_elements: elements per receive ULA panel (8); 3 panels turn with the robot (body frame).
        tx_columns, tx_rows: transmit URA panel size (4 × 4); 3 panels fixed in the world frame.
        num_beams: transmit beams on a uniform azimuth grid starting at -180° (48 → 7.5° apart); each is
            formed by the panel whose boresight is nearest.
        aoa_grid_deg: resolution of the receive angle scan.
    """

    rx_elements: int = 8
    tx_columns: int = 4
    tx_rows: int = 4
    num_beams: int = 48
    aoa_grid_deg: float = 1.0

    @property
    def num_rx(self) -> int:
        return len(PANEL_AZIMUTHS_DEG) * self.rx_elements

    @cached_property
    def beam_azimuths_deg(self) -> np.ndarray:
        """``(B,)`` beam pointing azimuths, world frame."""
        return -180.0 + np.arange(self.num_beams) * 360.0 / self.num_beams

    @cached_property
    def aoa_scan_deg(self) -> np.ndarray:
        """``(S,)`` receive scan angles in the body frame, (-180, 180]."""
        return np.arange(-180.0 + self.aoa_grid_deg, 180.0 + 1e-9, self.aoa_grid_deg)

    def rx_response(self, body_deg: np.ndarray) -> np.ndarray:
        """``(..., 3 * rx_elements)`` complex response of the receive elements to waves from ``body_deg``.

        Panel-major order: elements 0-7 face 0°, 8-15 face +120°, 16-23 face -120°. Unit gain per element
        at boresight, so coherent combining over one panel gives at most ``rx_elements`` (9 dB).
        """
        body = np.asarray(body_deg, dtype=float)[..., None, None]
        rel = body - np.asarray(PANEL_AZIMUTHS_DEG)[:, None]  # (..., 3, 1)
        n = np.arange(self.rx_elements)
        phase = np.exp(1j * np.pi * n * np.sin(np.radians(rel)))  # (..., 3, 8)
        out = element_amplitude(rel) * phase
        return out.reshape(*np.shape(body_deg), self.num_rx)

    def tx_beam_gain(self, world_deg: np.ndarray) -> np.ndarray:
        """``(..., B)`` complex gain of each transmit beam towards azimuth ``world_deg`` (horizontal).

        Beam weights are unit-norm steering vectors over the panel's columns and rows; the peak power gain
        is ``tx_columns * tx_rows`` (16, 12 dB) at boresight.
        """
        az = np.asarray(world_deg, dtype=float)[..., None]  # (..., 1)
        beams = self.beam_azimuths_deg
        panel = np.asarray(PANEL_AZIMUTHS_DEG)[np.argmin(np.abs(_wrap(beams[:, None] - PANEL_AZIMUTHS_DEG)),
                                                         axis=1)]  # (B,)
        rel_path = np.radians(az - panel)  # (..., B)
        rel_beam = np.radians(beams - panel)
        n = np.arange(self.tx_columns)
        u = np.pi * (np.sin(rel_path) - np.sin(rel_beam))  # (..., B)
        array_factor = np.exp(1j * n * u[..., None]).sum(-1) / np.sqrt(self.tx_columns)
        vertical = np.sqrt(self.tx_rows)  # rows steered to the horizon, paths are horizontal
        return array_factor * vertical * element_amplitude(np.degrees(rel_path))

    @cached_property
    def rx_scan_matrix(self) -> np.ndarray:
        """``(S, 3, rx_elements)`` unit-norm per-panel steering vectors for the AoA scan."""
        r = self.rx_response(self.aoa_scan_deg).reshape(-1, len(PANEL_AZIMUTHS_DEG), self.rx_elements)
        norm = np.linalg.norm(r, axis=2, keepdims=True)
        return np.where(norm > 0, r / np.maximum(norm, 1e-12), 0.0)

    @cached_property
    def beam_sum_factor(self) -> np.ndarray:
        """``(B,)`` total beam power over all beams divided by the best beam's, for a path at each beam.

        Converts the estimator's singular value (which collects every beam's energy) to the SNR of the
        path with its best beam.
        """
        g = np.abs(self.tx_beam_gain(self.beam_azimuths_deg)) ** 2  # (B, B)
        return g.sum(1) / g.max(1)
