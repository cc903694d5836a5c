"""WAN's beam-sweep measurement synthesised from ray-traced paths, and its low-rank path estimator."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from piprl.radio.arrays import ArrayConfig
from piprl.radio.config import RadioConfig


@dataclass(frozen=True)
class ChannelPaths:
    """The multipath at one receiver position (``L`` paths), as the measurement needs it.

    Attributes:
        power_dbm: ``(L,)`` received power with isotropic antennas.
        phase_rad: ``(L,)`` phase of each path's complex gain.
        delay_s: ``(L,)`` propagation delay.
        aoa_deg: ``(L,)`` arrival azimuth, world frame (towards where the wave comes from).
        aod_deg: ``(L,)`` departure azimuth, world frame.
    """

    power_dbm: np.ndarray
    phase_rad: np.ndarray
    delay_s: np.ndarray
    aoa_deg: np.ndarray
    aod_deg: np.ndarray


@dataclass(frozen=True)
class PathEstimate:
    """Up to ``K`` estimated paths, strongest singular value first; undetected slots are NaN.

    Attributes:
        aoa_deg: ``(K,)`` arrival azimuth in the world frame, through the robot's *estimated* heading.
        aod_deg: ``(K,)`` departure azimuth (the transmit beam with the most energy), world frame.
        snr_db: ``(K,)`` SNR of the path with its best transmit beam and full receive-array combining.
    """

    aoa_deg: np.ndarray
    aod_deg: np.ndarray
    snr_db: np.ndarray

    @property
    def num_detected(self) -> int:
        return int(np.isfinite(self.snr_db).sum())


@dataclass(frozen=True)
class MeasurementConfig:
    """The beam-sweep measurement and the estimator (WAN).

    Attributes:
        nfft: delay samples per measurement (1 / bandwidth apart: 2.5 ns at 400 MHz).
        window_taps: taps kept each side of the peak delay (5 → 11 taps).
        num_paths: singular pairs turned into paths (5).
        max_offset_taps: the common random timing offset is uniform in ``[0, max_offset_taps)`` taps.
        synthesis_paths: strongest ray-traced paths synthesised (weaker ones are below the noise).
        detection_factor: a singular value counts as a path when its square exceeds this many times
            the largest one pure noise would give (``(sqrt(24) + sqrt(528))^2``); 1.5 is 1.8 dB.
    """

    nfft: int = 1024
    window_taps: int = 5
    num_paths: int = 5
    max_offset_taps: int = 256
    synthesis_paths: int = 10
    detection_factor: float = 1.5


@dataclass
class BeamSweep:
    """Synthesises WAN's measurement tensor and estimates paths from it.

    The full tensor is ``nfft × 8 × 3 × 48`` (delay × element × panel × transmit beam). The sounding
    sequence spans ``nfft`` samples, so each delay tap carries ``10·log10(nfft)`` (30 dB) of processing
    gain over the single-sample SNR; reported SNRs take it back out, so they are on the single-sample,
    beamformed scale of :meth:`path_snr_db` (WAN's scale: about 50 dB in line of sight in Bowlus) while
    paths down to about -7 dB are still detected. Only the
    ``2 * window_taps + 1`` taps around the peak reach the estimator, so only those are synthesised in
    full; the peak is chosen from every tap's energy drawn with the exact noisy distribution
    (non-central chi-square), so noise still decides the peak when the signal is weak. Entries are in
    units of the noise: every entry carries complex Gaussian noise of variance 1.
    """

    radio: RadioConfig = field(default_factory=RadioConfig)
    arrays: ArrayConfig = field(default_factory=ArrayConfig)
    config: MeasurementConfig = field(default_factory=MeasurementConfig)

    @cached_property
    def _scan_conj(self) -> np.ndarray:
        return np.ascontiguousarray(self.arrays.rx_scan_matrix.conj().transpose(1, 0, 2))  # (3, S, 8)

    @property
    def _processing_gain_db(self) -> float:
        return 10 * np.log10(self.config.nfft)

    @cached_property
    def _window_energy(self) -> float:
        """Mean fraction of a path's pulse energy inside the window (uniform fractional delay)."""
        k = np.arange(-self.config.window_taps, self.config.window_taps + 1)
        f = np.linspace(-0.5, 0.5, 101)
        return float(np.mean((np.sinc(k[None, :] + f[:, None]) ** 2).sum(1)))

    # ------------------------------------------------------------------------------ measurement
    def measure(self, paths: ChannelPaths, heading_deg: float, rng: np.random.Generator) -> np.ndarray:
        """The ``(2W+1, 24, 48)`` complex window of the measurement around its peak delay.

        ``heading_deg`` is the robot's *true* heading: the receive panels turn with the body.
        """
        cfg, arr = self.config, self.arrays
        n_e, n_b = arr.num_rx, arr.num_beams
        keep = np.argsort(-np.nan_to_num(paths.power_dbm, nan=-np.inf))[: cfg.synthesis_paths]
        keep = keep[np.isfinite(paths.power_dbm[keep])]
        snr_db = paths.power_dbm[keep] - self.radio.noise_power_dbm + self._processing_gain_db
        amp = 10 ** (snr_db / 20) * np.exp(1j * paths.phase_rad[keep])
        R = arr.rx_response(paths.aoa_deg[keep] - heading_deg)  # (L, 24)
        T = arr.tx_beam_gain(paths.aod_deg[keep])  # (L, 48)
        offset = rng.uniform(0, cfg.max_offset_taps)
        d = paths.delay_s[keep] * self.radio.bandwidth_hz + offset  # (L,) delays in taps

        # every tap's noisy energy, to find the peak as a real receiver would
        taps = np.arange(cfg.nfft)
        P = np.sinc(taps[:, None] - d[None, :]) * amp[None, :]  # (nfft, L)
        gram = (R @ R.conj().T) * (T @ T.conj().T)  # (L, L)
        energy = ((P @ gram) * P.conj()).sum(axis=1).real.clip(0)
        noisy = rng.noncentral_chisquare(2 * n_e * n_b, 2 * energy) / 2
        peak = int(np.argmax(noisy))

        lo = int(np.clip(peak - cfg.window_taps, 0, cfg.nfft - 2 * cfg.window_taps - 1))
        Pw = P[lo:lo + 2 * cfg.window_taps + 1]  # (11, L)
        signal = (Pw[:, :, None] * R[None]).transpose(0, 2, 1) @ T  # (11, 24, 48)
        noise = rng.standard_normal((*signal.shape, 2)) @ np.array([1.0, 1.0j]) / np.sqrt(2)
        return signal + noise

    # -------------------------------------------------------------------------------- estimation
    def estimate(self, window: np.ndarray, heading_deg: float) -> PathEstimate:
        """WAN's low-rank estimate from a measurement window; ``heading_deg`` is the *estimated* heading."""
        cfg, arr = self.config, self.arrays
        n_t, n_e, n_b = window.shape
        Y = window.transpose(1, 0, 2).reshape(n_e, n_t * n_b)  # 24 × 528
        # the SVD's left pairs from the 24 × 24 Gram matrix: same result, a tenth of the time
        eigval, eigvec = np.linalg.eigh(Y @ Y.conj().T)
        k = cfg.num_paths
        U, s2 = eigvec[:, ::-1][:, :k], eigval[::-1][:k].clip(0)  # (24, K), squared singular values
        right = U.conj().T @ Y  # (K, 528): s_k times the right singular vectors
        u = U.T.reshape(k, -1, arr.rx_elements)  # (K, 3, 8)
        # per panel: (3, S, 8) @ (3, 8, K) -> (3, S, K); non-coherent sum over panels
        spectrum = (np.abs(self._scan_conj @ u.transpose(1, 2, 0)) ** 2).sum(0).T  # (K, S)
        aoa_body = arr.aoa_scan_deg[np.argmax(spectrum, axis=1)]
        beam = np.argmax((np.abs(right.reshape(k, n_t, n_b)) ** 2).sum(1), axis=1)
        noise_edge = (np.sqrt(n_e) + np.sqrt(n_t * n_b)) ** 2
        signal = s2 - (n_e + n_t * n_b)
        detected = s2 > cfg.detection_factor * noise_edge
        snr = (10 * np.log10(np.maximum(signal, 1e-12) / (arr.beam_sum_factor[beam] * self._window_energy))
               - self._processing_gain_db)
        nan = np.full(k, np.nan)
        return PathEstimate(
            aoa_deg=np.where(detected, (aoa_body + heading_deg + 180.0) % 360.0 - 180.0, nan),
            aod_deg=np.where(detected, arr.beam_azimuths_deg[beam], nan),
            snr_db=np.where(detected, snr, nan),
        )

    def path_snr_db(self, paths: ChannelPaths, heading_deg: float) -> np.ndarray:
        """The SNR the estimator aims at, per path: best transmit beam, coherent receive combining."""
        rx_gain = (np.abs(self.arrays.rx_response(paths.aoa_deg - heading_deg)) ** 2).sum(-1)
        tx_gain = (np.abs(self.arrays.tx_beam_gain(paths.aod_deg)) ** 2).max(-1)
        return paths.power_dbm - self.radio.noise_power_dbm + 10 * np.log10(rx_gain * tx_gain)
