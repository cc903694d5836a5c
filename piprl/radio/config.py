"""The radio configuration: carrier, link budget, scene geometry and ray-tracing settings."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from dataclasses import dataclass
from typing import ClassVar

from piprl.checks import Range, check_ranges, positive, whole
from piprl.errors import BadValue

CROSSING_ORDERS = ("second", "one", "none")
# Sionna RT's ITU-R P.2040 materials (``ITURadioMaterial``), whose permittivity and conductivity follow frequency;
# named here so that checking a configuration does not import Sionna (a test keeps the two lists equal)
ITU_MATERIALS = ("vacuum", "concrete", "brick", "plasterboard", "wood", "glass", "clear_acrylic", "ceiling_board",
                 "chipboard", "plywood", "marble", "floorboard", "vinyl_tile", "carpet_tile", "asphalt_concrete",
                 "metal", "very_dry_ground", "medium_dry_ground", "wet_ground")
# Materials of fixed (relative permittivity, conductivity in S/m): "wan_drywall" is the ITU layered drywall WAN's
# README gives for every extruded edge of its Wireless InSite scenes, furniture included, at 28 GHz
FIXED_MATERIALS = {"wan_drywall": (2.94, 0.1226)}
BOLTZMANN_NOISE_DBM_PER_HZ = -174.0
SPEED_OF_LIGHT_M_S = 299_792_458.0


# Sionna's memory in one solver call grows with rays × receivers (100,000 × 1,000 passed 18.8 GB on a 24 GiB
# machine; 100,000 × 100 took 7.2 GB): receivers per call are chosen so that their product stays below this
MAX_RAY_RECEIVERS = 15_000_000
RADIO_RANGES = {
    "frequency_hz": Range(1e8, 3e11), "bandwidth_hz": Range(1e6, 1e10), "tx_power_dbm": Range(-50, 60),
    "noise_figure_db": Range(0, 30), "tx_height_m": positive(20), "rx_height_m": positive(20),
    "ceiling_height_m": positive(20), "wall_overhang_m": Range(0, 5), "wall_thickness_m": positive(1),
    "furniture_thickness_m": positive(1), "polygon_tolerance_m": Range(0, 1),
    "max_depth": whole(0, 10, why="each interaction multiplies the paths the solver follows"),
    "max_refractions": whole(0, 10),
    "wall_core_db_per_m": Range(0, 10_000),
    "samples_per_src": whole(1, 10_000_000, why="the solver's time and memory grow with the rays"),
    "ray_elevation_deg": positive(90, why="below 90 only with tx_height_m == rx_height_m and no floor and ceiling"),
    "rx_spacing_cells": whole(1, 100),
    "rx_chunk": whole(1, 1_000_000, why="a call takes fewer when rays × receivers would pass 15,000,000"),
    "max_paths": whole(1, 100, why="a radio map holds max_paths slots per receiver"),
    "seed": whole(0, 2**31 - 1),
    "outage_snr_db": Range(-100, 100),
}


@dataclass(frozen=True)
class RadioConfig:
    """Everything that determines a radio map; its hash names the cache file.

    Link budget (DESIGN.md, WAN): 28 GHz, 400 MHz, 23 dBm transmit power, 7 dB noise figure, thermal
    noise -174 dBm/Hz. Geometry: transmitter and receiver 1.5 m above the floor (WAN), walls 3 m high as
    closed prisms that reach ``wall_overhang_m`` past floor and ceiling.

    Walls let 28 GHz through. Sionna RT treats every face a ray meets as a thin slab of the face's material
    and thickness, and a wall is a closed prism, so a ray crossing a wall meets two faces. The defaults are the
    ``wan`` radio world (``docs/radio.md``, "Two radio worlds"), calibrated to WAN's Wireless InSite scenes:
    every face, furniture included, is WAN's layered drywall (εr 2.94, σ 0.1226 S/m at 28 GHz), 0.2 m a face
    (fitted to WAN's Bowlus labels), tracing depth 6 so that a path can cross three walls, and 25,000 rays
    within 2° of the horizontal, where link states have converged (fewer than 0.8 % change on doubling). The
    ``physical`` world makes each face one 12.5 mm board of ITU plasterboard (ITU-R P.2040: εr 2.73,
    σ 0.0085·f^0.9523 S/m), one crossing a layered drywall of two boards around the stud cavity (5.5-9 dB per
    wall, the range measured for interior drywall at 28 GHz), and furniture 12.5 mm of ITU wood a face; the
    ``quick`` world is the physical one at 3,000 rays over the whole sphere and depth 5, which has not
    converged but traces a map in seconds (the tests' radio). ``wall_core_db_per_m`` can add a loss per metre
    a ray runs inside a wall region (a wall's core, or for thick regions the outside of the building); 0 by
    default.

    A path's NLOS order counts its reflections and diffractions, and ``crossing_order`` says what a crossing of
    a wall or a piece of furniture (a refraction into a prism and one out) adds: ``"second"`` (the default)
    makes the path at least second order; ``"one"`` counts it as one interaction, as Wireless InSite counts a
    transmission; ``"none"`` adds nothing. On WAN's Bowlus labels they agree with 93.5 %, 93.4 % and 70.6 % of
    receivers. ``"second"`` is the default because first-order NLOS must mean a path the robot can walk
    back along (the paper's reverse-AoA prior and DESIGN.md: one reflection or diffraction): under ``"one"`` a
    room behind one wall is first-order and reverse AoA walks into the wall and back (``results/crossing_one``).
    ``"one"`` is learned better by the link-state classifier (0.861 on P-U against 0.774;
    ``benchmarks/label_rules.py``).

    Attributes:
        frequency_hz: carrier frequency.
        bandwidth_hz: measurement bandwidth (also the delay resolution, 1 / bandwidth).
        tx_power_dbm: transmit power.
        noise_figure_db: receiver noise figure.
        tx_height_m, rx_height_m: antenna heights above the floor.
        ceiling_height_m: floor-to-ceiling height; walls are extruded over it.
        wall_overhang_m: how far wall prisms reach past the floor and the ceiling.
        wall_material, furniture_material: an ITU-R P.2040 material of Sionna RT (plasterboard, wood, concrete,
            …), or wan_drywall: WAN's layered drywall, εr 2.94 and σ 0.1226 S/m at every frequency.
        wall_thickness_m: slab thickness of the wall material, per face (one board).
        furniture_thickness_m: slab thickness of the furniture material, per face.
        furniture: extrude furniture footprints as full-height obstacles too.
        floor_and_ceiling: add a concrete floor and a ceiling-board ceiling (ground and ceiling bounces).
        polygon_tolerance_m: simplification tolerance of the extruded polygons.
        max_depth: most interactions per path.
        max_refractions: most refractions (transmissions into or out of a wall or a piece of furniture, two per
            crossing) a kept path may have; paths with more are dropped. Wireless InSite limits transmissions
            apart from reflections; 10 (the default) keeps every path ``max_depth`` allows.
        diffraction: first-order edge diffraction on wedges.
        refraction: transmission through walls and furniture.
        crossing_order: what a crossing of a wall or furniture adds to a path's NLOS order: second, one or none.
        wall_core_db_per_m: extra loss per metre a path runs inside a wall region, dB/m.
        samples_per_src: rays shot per transmitter.
        ray_elevation_deg: the rays leave within this elevation of the horizontal, on Sionna RT's Fibonacci
            lattice squeezed into that band of the sphere; 90 is the whole sphere, Sionna RT's own. Between
            antennas at one height, with vertical walls and no floor or ceiling, every path is horizontal, and a
            ray that leaves steeply only finds again, over a shorter reach, the walls a flatter one finds; so a
            narrow band finds the same paths with fewer rays (``docs/radio.md``, "Convergence"). Below 90 it
            needs ``tx_height_m == rx_height_m`` and no floor and ceiling.
        seed: the solver's random seed. Rays leave on a fixed Fibonacci lattice, but which wedge a ray that hits
            near an edge diffracts on is drawn at random (Sionna RT samples diffraction candidates), so two seeds
            differ where a diffracted path was found by few rays: how much is a measure of convergence
            (``benchmarks/radio_convergence.py --seeds``).
        rx_spacing_cells: receivers on every n-th cell (3 × 5 cm = WAN's 0.15 m grid).
        rx_offset_cells: ``(row, col)`` of the first lattice cell; ``(2, 1)`` puts the lattice on WAN's
            receiver positions for the Gibson maps (x = 0.05 + 0.15 i, y = -0.10 - 0.15 j).
        rx_chunk: receivers per solver call, at most: the solver's memory grows with rays × receivers per call,
            so a call takes at most ``MAX_RAY_RECEIVERS // samples_per_src`` receivers (:attr:`receivers_per_call`).
        max_paths: paths kept per receiver, strongest first.
        outage_snr_db: a receiver is in outage when no path reaches this beamformed SNR (the estimator's
            detection limit is -9 to -11 dB).
    """

    frequency_hz: float = 28e9
    bandwidth_hz: float = 400e6
    tx_power_dbm: float = 23.0
    noise_figure_db: float = 7.0
    tx_height_m: float = 1.5
    rx_height_m: float = 1.5
    ceiling_height_m: float = 3.0
    wall_overhang_m: float = 0.5
    wall_material: str = "wan_drywall"
    furniture_material: str = "wan_drywall"
    wall_thickness_m: float = 0.2
    furniture_thickness_m: float = 0.0125
    furniture: bool = True
    floor_and_ceiling: bool = False
    polygon_tolerance_m: float = 0.05
    max_depth: int = 6
    max_refractions: int = 10
    diffraction: bool = True
    refraction: bool = True
    crossing_order: str = "second"
    wall_core_db_per_m: float = 0.0
    samples_per_src: int = 25_000
    ray_elevation_deg: float = 2.0
    seed: int = 42
    rx_spacing_cells: int = 3
    rx_offset_cells: tuple[int, int] = (2, 1)
    rx_chunk: int = 1000
    max_paths: int = 25
    outage_snr_db: float = -10.0

    RANGES: ClassVar[dict[str, Range]] = RADIO_RANGES

    def peak_memory_gb(self, receivers: int | None = None) -> float:
        """What a trace of ``receivers`` (None: a full solver call) may take, in GB: Sionna RT's baseline and its
        growth with rays × receivers per call, fitted with a margin to the peaks measured on the 2-core machine
        (2.8 GB for a room at 3,000 × 10, 5.4 GB for Bowlus at 3,000 × 1,000, 8.4-9.2 GB at 15 million, 10 GB at
        depth 6; 100,000 × 1,000 passed 18.8 GB). An estimate, not a bound."""
        per_call = self.receivers_per_call if receivers is None else min(self.receivers_per_call, receivers)
        ray_receivers_m = self.samples_per_src * per_call / 1e6
        return (4.5 + 0.32 * ray_receivers_m) * (1.0 + 0.1 * max(0, self.max_depth - 5))

    def trace_cpu_s(self, receivers: int) -> float:
        """What a trace of ``receivers`` takes, roughly, in CPU seconds on one core of the 2-core machine: it grows
        with rays × receivers (``benchmarks/radio_time_split.py``), 0.65 µs each at depth 5 (P7 at 100,000 rays,
        1,939 receivers: 126 s), about 1.4 times as much per level of depth past 5 (Bowlus: 489 s against 356)."""
        return 6.5e-7 * receivers * self.samples_per_src * 1.4 ** max(0, self.max_depth - 5)

    @property
    def receivers_per_call(self) -> int:
        """Receivers per solver call: ``rx_chunk``, fewer where rays × receivers would pass the memory budget."""
        return max(1, min(self.rx_chunk, MAX_RAY_RECEIVERS // self.samples_per_src))

    def __post_init__(self):
        check_ranges(self, self.RANGES)
        for name in ("tx_height_m", "rx_height_m"):
            if getattr(self, name) >= self.ceiling_height_m:
                raise BadValue(f"RadioConfig.{name}: must be below the ceiling ({self.ceiling_height_m} m), "
                                 f"got {getattr(self, name)}")
        for name in ("wall_material", "furniture_material"):
            if getattr(self, name) not in ITU_MATERIALS and getattr(self, name) not in FIXED_MATERIALS:
                raise BadValue(f"RadioConfig.{name}: one of {', '.join(ITU_MATERIALS + tuple(FIXED_MATERIALS))}, "
                               f"got {getattr(self, name)!r}")
        if self.ray_elevation_deg < 90 and (self.floor_and_ceiling or self.tx_height_m != self.rx_height_m):
            raise BadValue(f"RadioConfig.ray_elevation_deg {self.ray_elevation_deg:g}: a band narrower than the "
                           "whole sphere (90) needs tx_height_m == rx_height_m and no floor and ceiling, where "
                           "every path is horizontal; these paths are not, so rays far off the horizontal are needed")
        if self.crossing_order not in CROSSING_ORDERS:
            raise BadValue(f"RadioConfig.crossing_order: one of {', '.join(CROSSING_ORDERS)}, got "
                             f"{self.crossing_order!r}")
        if len(self.rx_offset_cells) != 2 or not all(whole(0, 99).holds(v) for v in self.rx_offset_cells):
            raise BadValue(f"RadioConfig.rx_offset_cells: must be two cell counts of 0 or more, got "
                             f"{self.rx_offset_cells!r}")

    @property
    def wavelength_m(self) -> float:
        return SPEED_OF_LIGHT_M_S / self.frequency_hz

    @property
    def noise_power_dbm(self) -> float:
        """Thermal noise over the bandwidth plus the noise figure (about -81 dBm)."""
        return BOLTZMANN_NOISE_DBM_PER_HZ + 10 * math.log10(self.bandwidth_hz) + self.noise_figure_db

    def digest(self) -> str:
        """A short content hash of every field."""
        text = json.dumps(_hashed(dataclasses.asdict(self)), sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def trace_fields(self) -> dict:
        """The fields that change ray-traced paths (noise and detection settings do not)."""
        return {k: v for k, v in _hashed(dataclasses.asdict(self)).items() if k not in _NOT_TRACED}


def _hashed(fields: dict) -> dict:
    """The fields as hashed: a field added later is left out at the value that does what piprl did before it
    existed, so radio maps, task files and classifiers made before keep their names."""
    return {k: v for k, v in fields.items() if k not in _BEFORE or _BEFORE[k] != v}


_BEFORE = {"crossing_order": "second", "seed": 42, "max_refractions": 10, "ray_elevation_deg": 90.0}
_NOT_TRACED = frozenset({"bandwidth_hz", "noise_figure_db", "outage_snr_db"})
